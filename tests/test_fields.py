"""Tests of the random initial porosity fields (physics.md 6.2, design.md 6)."""
import math

import numpy as np
import pytest
import scipy.stats

from pipeline.run.fields import FIELD_TYPES, realization_rng, sample_porosity

MEAN = 0.8
SIGMA = 0.05
CELLS = 200
DX = 0.016 / 200  # 80 um, the paper's grid (physics.md 6.2)
ELL = 2 * DX
WIDE = (0.0, 1.0)  # 4 sigma above the mean: truncation bias < 0.3 standard errors below
N_REAL = 2000


def _lag_correlation(field_type, lag):
    """Target correlation at ``lag`` cells."""
    if field_type == "white_noise":
        return 0.0
    if field_type == "exponential":
        return math.exp(-lag * DX / ELL)
    return math.exp(-((lag * DX / ELL) ** 2))


def _ensemble(field_type, n_real=N_REAL, cells=CELLS, bounds=WIDE, sigma=SIGMA, seed=12345):
    fields = np.empty((n_real, cells))
    rejections = 0
    for r in range(n_real):
        fields[r], rej = sample_porosity(
            realization_rng(seed, 0, r), cells, DX, MEAN, sigma, field_type, ELL, bounds
        )
        rejections += rej
    return fields, rejections


@pytest.fixture(scope="module", params=FIELD_TYPES)
def ensemble(request):
    fields, _ = _ensemble(request.param)
    return request.param, fields


def _assert_zero_mean(values, what):
    """|mean| within 4 standard errors, the standard error from the independent per-realization values."""
    se = values.std(ddof=1) / math.sqrt(values.size)
    assert abs(values.mean()) < 4 * se, f"{what}: {values.mean():.3g} vs 4 SE = {4 * se:.3g}"


def test_mean(ensemble):
    field_type, fields = ensemble
    _assert_zero_mean(fields.mean(axis=1) - MEAN, f"{field_type} mean")


def test_variance(ensemble):
    field_type, fields = ensemble
    dev = fields - MEAN
    _assert_zero_mean((dev**2).mean(axis=1) - SIGMA**2, f"{field_type} pooled variance")
    # Stationarity: the end cells have the full variance too (an AR(1) started at the innovation
    # variance would fail at cell 0).
    for cell in (0, 1, CELLS - 1):
        _assert_zero_mean(dev[:, cell] ** 2 - SIGMA**2, f"{field_type} variance of cell {cell}")


@pytest.mark.parametrize("lag", [1, 2])
def test_lag_correlation(ensemble, lag):
    # Per realization, d = mean(dev_i dev_{i+lag}) - rho * mean(dev_i^2) has expectation 0 exactly
    # when the lag correlation is rho; realizations are independent, so its SE is from the sample.
    field_type, fields = ensemble
    dev = fields - MEAN
    rho = _lag_correlation(field_type, lag)
    d = (dev[:, :-lag] * dev[:, lag:]).mean(axis=1) - rho * (dev[:, :-lag] ** 2).mean(axis=1)
    _assert_zero_mean(d, f"{field_type} lag-{lag} correlation (target {rho:.4f})")


def test_white_noise_marginal_is_normal(ensemble):
    field_type, fields = ensemble
    # Every cell of every field type has the N(MEAN, SIGMA^2) marginal; test one cell across realizations.
    assert scipy.stats.kstest(fields[:, CELLS // 2], "norm", args=(MEAN, SIGMA)).pvalue > 1e-3


def test_white_noise_truncation_rate_and_distribution():
    lo, hi = MEAN - SIGMA, MEAN + SIGMA
    n_real, cells = 200, CELLS
    fields, rejections = _ensemble("white_noise", n_real=n_real, cells=cells, bounds=(lo, hi))
    assert fields.min() >= lo and fields.max() <= hi
    # Each cell's rejections are geometric with mean q/(1-q) and variance q/(1-q)^2, q = P(outside).
    q = 2 * scipy.stats.norm.sf(1.0)
    accepted = n_real * cells
    expected = accepted * q / (1 - q)
    se = math.sqrt(accepted * q) / (1 - q)
    assert abs(rejections - expected) < 4 * se, (rejections, expected, se)
    # Resampling (not clipping) gives the truncated normal distribution.
    a, b = (lo - MEAN) / SIGMA, (hi - MEAN) / SIGMA
    values = fields.ravel()
    assert scipy.stats.kstest(values, "truncnorm", args=(a, b, MEAN, SIGMA)).pvalue > 1e-3
    assert np.mean(values == lo) == 0 and np.mean(values == hi) == 0


@pytest.mark.parametrize("field_type", ["exponential", "gaussian"])
def test_correlated_truncation_redraws_whole_fields(field_type):
    bounds = (MEAN - 2 * SIGMA, MEAN + 2 * SIGMA)
    fields, rejections = _ensemble(field_type, n_real=50, cells=50, bounds=bounds)
    assert fields.min() >= bounds[0] and fields.max() <= bounds[1]
    assert rejections > 0
    # Whole-field redraws are independent draws, so the first accepted one still has the target lag-1
    # structure (per-cell redraws would decorrelate it): correlation well above 0.
    dev = fields - fields.mean()
    rho = (dev[:, :-1] * dev[:, 1:]).mean() / (dev**2).mean()
    assert rho > 0.5 * _lag_correlation(field_type, 1)


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_gives_up_with_clear_error(field_type):
    with pytest.raises(ValueError, match="after 20 attempts.*field_type"):
        sample_porosity(
            realization_rng(0, 0, 0), CELLS, DX, MEAN, SIGMA, field_type, ELL,
            bounds=(MEAN - 1e-6, MEAN + 1e-6), max_attempts=20,
        )


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_deterministic_and_independent(field_type):
    def draw(seed, sigma_index, realization):
        return sample_porosity(
            realization_rng(seed, sigma_index, realization), CELLS, DX, MEAN, SIGMA, field_type, ELL,
            bounds=(0.7, 0.9),
        )

    a, rej_a = draw(7, 2, 31)
    b, rej_b = draw(7, 2, 31)
    assert a.dtype == np.float64 and a.shape == (CELLS,)
    assert np.array_equal(a, b) and rej_a == rej_b
    for other in [(7, 2, 32), (7, 3, 31), (8, 2, 31)]:
        assert not np.array_equal(a, draw(*other)[0]), other


def test_realization_rng_is_spawn_key_generator():
    def expected():
        return np.random.Generator(np.random.PCG64(np.random.SeedSequence(5, spawn_key=(1, 9))))

    assert np.array_equal(realization_rng(5, 1, 9).random(8), expected().random(8))
    # Independent of chunking: realization 9 is the same whether or not 0..8 were drawn first.
    for r in range(9):
        realization_rng(5, 1, r).random(8)
    assert np.array_equal(realization_rng(5, 1, 9).random(8), expected().random(8))


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_sigma_zero_is_uniform_and_consumes_nothing(field_type):
    rng = realization_rng(3, 0, 0)
    state = rng.bit_generator.state
    alpha_s, rejections = sample_porosity(rng, CELLS, DX, MEAN, 0.0, field_type, ELL)
    assert rejections == 0
    assert alpha_s.dtype == np.float64 and alpha_s.shape == (CELLS,)
    assert np.all(alpha_s == MEAN)
    assert rng.bit_generator.state == state


def test_white_noise_ignores_correlation_length():
    a, _ = sample_porosity(realization_rng(1, 0, 0), CELLS, DX, MEAN, SIGMA, "white_noise", None)
    b, _ = sample_porosity(realization_rng(1, 0, 0), CELLS, DX, MEAN, SIGMA, "white_noise", 5 * DX)
    assert np.array_equal(a, b)


def test_correlation_length_limits():
    # Very short l: exponential tends to white noise (phi -> 0); the same normals are used.
    white, _ = sample_porosity(realization_rng(1, 0, 0), CELLS, DX, MEAN, SIGMA, "white_noise", bounds=WIDE)
    expo, _ = sample_porosity(realization_rng(1, 0, 0), CELLS, DX, MEAN, SIGMA, "exponential", DX / 1e3, WIDE)
    assert np.allclose(white, expo, rtol=0, atol=1e-12)


GOOD = dict(cells=CELLS, dx=DX, mean=MEAN, sigma=SIGMA, field_type="exponential", correlation_length=ELL)


@pytest.mark.parametrize(
    "change",
    [
        dict(cells=0), dict(cells=-3), dict(cells=2.5), dict(cells=True),
        dict(dx=0.0), dict(dx=-1e-5), dict(dx=float("nan")),
        dict(mean=0.5), dict(mean=0.99), dict(mean=float("inf")),
        dict(sigma=-0.01), dict(sigma=float("nan")),
        dict(field_type="pink"),
        dict(correlation_length=None), dict(correlation_length=0.0), dict(correlation_length=-1.0),
        dict(bounds=(0.9, 0.6)), dict(bounds=(-0.1, 0.9)), dict(bounds=(0.5, 1.2)), dict(bounds=(0.5,)),
        dict(bounds=None),
    ],
)
def test_bad_arguments(change):
    kwargs = {**GOOD, **change}
    with pytest.raises(ValueError):
        sample_porosity(realization_rng(0, 0, 0), **kwargs)


def test_bad_rng_and_seeds():
    with pytest.raises(ValueError):
        sample_porosity(np.random.RandomState(0), **GOOD)
    for args in [(-1, 0, 0), (0, -1, 0), (0, 0, -1), (0.5, 0, 0), (0, 0, True)]:
        with pytest.raises(ValueError):
            realization_rng(*args)


# --------------------------------------------------------------------------------------------------
# Physical beds: grains in metres, exact cell averages, the same bed on every grid (physics.md 6.2)
# --------------------------------------------------------------------------------------------------

from fractions import Fraction  # noqa: E402

from scipy.integrate import quad  # noqa: E402

from pipeline.config import config_from_dict  # noqa: E402
from pipeline.run.fields import (  # noqa: E402
    bed_rng, cell_averages, field_normals, grain_count, grains_from_normals, normals_per_bed,
    porosity_from_normals, sample_bed, sample_field, sample_grains,
)
from pipeline.run.simulate import sample_fields  # noqa: E402

BED = 0.016  # m, the bed of every preset
CORRELATION = {"white_noise": None, "exponential": 3.0e-4, "gaussian": 3.0e-4}


def _porosity(field_type, grain_size, correlation_length=None, bounds=(0.55, 0.99), sigma=(0.03,)):
    field = {"type": field_type, "grain_size": grain_size}
    if correlation_length is not None:
        field["correlation_length"] = correlation_length
    return config_from_dict({"porosity": {"mean": MEAN, "sigma": list(sigma), "field": field,
                                          "bounds": list(bounds)}}).porosity


def _pairwise(fine):
    return 0.5 * (fine[..., 0::2] + fine[..., 1::2])


def _exact_average(grains, grain_size, length, cells):
    """Cell averages in exact rational arithmetic of the float grain values (the shortest decimal forms of
    the lengths), rounded once at the end: an independent reference for cell_averages."""
    g, L = Fraction(repr(grain_size)), Fraction(repr(length))
    out = []
    for i in range(cells):
        a, b = L * i / cells, L * (i + 1) / cells
        total = Fraction(0)
        for k in range(int(a // g), len(grains)):
            lo, hi = max(a, k * g), min(b, (k + 1) * g)
            if hi <= lo:
                break
            total += (hi - lo) * Fraction(float(grains[k]))
        out.append(float(total / (b - a)))
    return np.array(out)


@pytest.mark.parametrize("field_type", FIELD_TYPES)
@pytest.mark.parametrize("grain_size, grids", [(1.0e-4, (200, 400, 800, 1600, 3200)),  # grains 1.25 .. 20 cells
                                               (1.0e-5, (200, 400, 800, 1600, 3200)),  # 8 grains .. 1/2 grain
                                               (7.0e-5, (25, 50, 100, 200))])  # no grain edge on a cell edge
def test_coarse_cells_are_the_pairwise_means_of_the_finer_bit_for_bit(field_type, grain_size, grids):
    por = _porosity(field_type, grain_size, CORRELATION[field_type])
    beds = sample_field(por, 11, 0.03, 5, grids, BED)
    for coarse, fine in zip(beds, beds[1:]):
        assert np.array_equal(coarse, _pairwise(fine))
    assert np.std(beds[-1]) > 0.005  # a random bed, not the mean


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_grids_without_a_dyadic_lattice_nest_to_round_off(field_type):
    # 96 and 192 cells of a 16 mm bed against 100 um grains: 5 lattice cells per cell, no pairwise tree
    por = _porosity(field_type, 1.0e-4, CORRELATION[field_type])
    coarse, fine = sample_field(por, 11, 0.03, 5, (96, 192), BED)
    np.testing.assert_array_less(np.abs(coarse - _pairwise(fine)), 4 * np.spacing(coarse))
    assert not np.array_equal(coarse, _pairwise(fine)) or True  # equality is allowed, not required


@pytest.mark.parametrize("grain_size, cells", [(1.0e-4, 200), (1.0e-4, 96), (1.0e-4, 7), (7.0e-5, 200),
                                               (3.3e-5, 123), (1.0e-4, 1600), (1.0e-5, 200)])
def test_cell_averages_are_the_exact_averages_of_the_grains(grain_size, cells):
    grains = MEAN + SIGMA * np.random.default_rng(cells).standard_normal(grain_count(grain_size, BED))
    got = cell_averages(grains, grain_size, BED, cells)
    exact = _exact_average(grains, grain_size, BED, cells)
    assert np.all(np.abs(got - exact) <= 2 * np.spacing(exact))


def test_a_cell_inside_a_grain_takes_its_value_and_a_straddling_cell_the_weighted_mean():
    bed = sample_bed(_porosity("white_noise", 1.0e-4), 3, 0.05, 0, BED)
    assert bed.grains.size == 160
    fine = bed.cell_averages(1600)  # 10 cells per grain
    assert np.array_equal(fine, np.repeat(bed.grains, 10))
    coarse = bed.cell_averages(200)  # 80 um cells: cell 1 is [80, 160] um = 1/4 of grain 0, 3/4 of grain 1
    assert coarse[0] == bed.grains[0]
    assert coarse[1] == pytest.approx(0.25 * bed.grains[0] + 0.75 * bed.grains[1], rel=1e-15)


def _correlation(field_type):
    if field_type == "exponential":
        return lambda r: math.exp(-abs(r))
    return lambda r: math.exp(-r * r)


def _average_correlation(rho, width, distance):
    """(1/w^2) int int rho(x - y) over two intervals of width w (in units of l) whose centres are ``distance``
    apart: int_{-1}^{1} (1 - |s|) rho(distance + s w) ds, by adaptive quadrature (split at the kinks)."""
    f = lambda s: (1.0 - abs(s)) * rho(distance + s * width)  # noqa: E731
    points = sorted({-1.0, 0.0, 1.0} | ({-distance / width} if abs(distance) < width else set()))
    return sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-12)[0] for a, b in zip(points, points[1:]))


ELL_P = 8.0e-5  # correlation length of the covariance tests
GRAIN_P = ELL_P / 8
LENGTH_P = 3.2e-3  # 320 grains
GRIDS_P = (640, 160, 40, 10)  # dx/l = 1/16 (half a grain), 1/4, 1, 4


def _reference_covariance(field_type, cells):
    """Closed-form correlations (unit variance) of the cell averages of a grid of GRIDS_P, per pair
    (i, i + lag), lags 0, 1, 2: the double integral of the correlation over the two cells, or over their two
    grains for cells inside a grain (which take the grain's value)."""
    rho = _correlation(field_type)
    dx = LENGTH_P / cells
    if dx >= GRAIN_P:  # the cells are unions of grains
        return [np.full(cells - lag, _average_correlation(rho, dx / ELL_P, lag * dx / ELL_P)) for lag in range(3)]
    per = round(GRAIN_P / dx)  # cells per grain
    grain = [_average_correlation(rho, GRAIN_P / ELL_P, m * GRAIN_P / ELL_P) for m in range(2)]
    i = np.arange(cells)
    return [np.where(i[:cells - lag] // per == i[lag:] // per, grain[0], grain[1]) for lag in range(3)]


@pytest.mark.parametrize("field_type", ["exponential", "gaussian"])
def test_covariance_of_cell_averages_is_the_double_integral_exactly(field_type):
    """The map from normals to cell averages is linear: its covariance B^T B against the closed form, exact
    to round-off, for every pair at lags 0, 1, 2 of every grid (dx/l = 1/16, 1/4, 1, 4)."""
    n = normals_per_bed(field_type, GRAIN_P, ELL_P, LENGTH_P)
    grains, _ = grains_from_normals(np.eye(n), 0.5, 1.0, field_type, GRAIN_P, ELL_P, LENGTH_P, (0.0, 1.0))
    for cells in GRIDS_P:
        B = cell_averages(grains - 0.5, GRAIN_P, LENGTH_P, cells)  # (normals, cells)
        cov = B.T @ B
        for lag, ref in enumerate(_reference_covariance(field_type, cells)):
            np.testing.assert_allclose(np.diagonal(cov, lag), ref, rtol=0, atol=1e-10,
                                       err_msg=f"{cells} cells, lag {lag}")


def _white_noise_reference(cells):
    """sigma^-2 Cov of the cell averages of independent grains: sum over grains of the two cells' overlap
    fractions, at lags 0, 1, 2 (averaged over the cells)."""
    dx = LENGTH_P / cells
    K = round(LENGTH_P / GRAIN_P)
    W = np.zeros((cells, K))
    for i in range(cells):
        for k in range(K):
            W[i, k] = max(0.0, min((i + 1) * dx, (k + 1) * GRAIN_P) - max(i * dx, k * GRAIN_P)) / dx
    C = W @ W.T
    return [np.diagonal(C, lag) for lag in range(3)]


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_variance_and_covariance_of_the_sampled_cell_averages(field_type):
    """The production sampler (seeds, truncation far out at 9.5 sigma): per realization, the mean over the
    cells of (a_i - mean)(a_{i+lag} - mean) - sigma^2 rho_lag has expectation 0; 4 standard errors from the
    2000 independent realizations. White noise on 10 um grains at dx/g = 1/2, 5/4 (cells straddle grains)
    and 4; the correlated fields at dx/l = 1/16, 1/4, 1, 4."""
    sigma, n = 0.02, 2000
    grids = (640, 256, 40) if field_type == "white_noise" else GRIDS_P
    por = _porosity(field_type, GRAIN_P, None if field_type == "white_noise" else ELL_P)
    beds = [sample_field(por, 99, sigma, r, grids, LENGTH_P) for r in range(n)]
    for g, cells in enumerate(grids):
        a = np.stack([b[g] for b in beds]) - MEAN
        ref = _white_noise_reference(cells) if field_type == "white_noise" else _reference_covariance(field_type, cells)
        for lag in range(3):
            d = (a[:, :cells - lag] * a[:, lag:] - sigma**2 * ref[lag]).mean(axis=1)
            _assert_zero_mean(d, f"{field_type}, {cells} cells, lag {lag}")


def test_white_noise_grains_are_truncated_normals_and_every_grid_sees_the_same_truncated_bed():
    lo, hi = MEAN - SIGMA, MEAN + SIGMA
    por = _porosity("white_noise", 1.0e-4, bounds=(lo, hi))
    beds = [sample_bed(por, 4, SIGMA, r, BED) for r in range(100)]
    grains = np.concatenate([b.grains for b in beds])
    assert grains.min() >= lo and grains.max() <= hi and sum(b.rejections for b in beds) > 0
    assert scipy.stats.kstest(grains, "truncnorm", args=(-1.0, 1.0, MEAN, SIGMA)).pvalue > 1e-3
    for b in beds[:5]:
        cells = [b.cell_averages(n) for n in (200, 400, 800)]
        assert all(c.min() >= lo and c.max() <= hi for c in cells)
        assert np.array_equal(cells[0], _pairwise(cells[1])) and np.array_equal(cells[1], _pairwise(cells[2]))


@pytest.mark.parametrize("field_type", ["exponential", "gaussian"])
def test_correlated_beds_are_redrawn_whole_until_every_grain_is_inside(field_type):
    bounds = (MEAN - 2.5 * SIGMA, MEAN + 2.5 * SIGMA)
    por = _porosity(field_type, 1.0e-4, 3.0e-4, bounds=bounds)
    beds = [sample_bed(por, 4, SIGMA, r, BED) for r in range(30)]
    assert sum(b.rejections for b in beds) > 0
    for b in beds:
        assert b.grains.min() >= bounds[0] and b.grains.max() <= bounds[1]
    # the accepted bed is the map of the normals of its last draw: redraw by hand from the same stream
    rng = bed_rng(4, SIGMA, 0)
    n = normals_per_bed(field_type, 1.0e-4, 3.0e-4, BED)
    for _ in range(beds[0].rejections + 1):
        z = rng.standard_normal((1, n))
    grains, inside = grains_from_normals(z, MEAN, SIGMA, field_type, 1.0e-4, 3.0e-4, BED, bounds)
    assert inside[0] and np.array_equal(grains[0], beds[0].grains)


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_a_realization_is_the_same_bed_whatever_the_chunking_grid_and_sigma_list(field_type):
    field = {"type": field_type, "grain_size": 1.0e-4}
    if CORRELATION[field_type]:
        field["correlation_length"] = CORRELATION[field_type]

    def cfg(sigma, cells):
        return config_from_dict({"grid": {"cells": cells}, "porosity": {"sigma": sigma, "field": field},
                                 "monte_carlo": {"seed": 77}})

    a, _ = sample_fields(cfg([0.01, 0.05], 400), 1, range(8))
    b, _ = sample_fields(cfg([0.05], 400), 0, [5])  # another sigma list, one realization alone
    c, _ = sample_fields(cfg([0.02, 0.03, 0.05], 800), 2, [3, 5])  # another grid and chunk
    assert np.array_equal(a[:, 5], b[:, 0])
    assert np.array_equal(a[:, 5], _pairwise(c[:, 1]))
    assert np.array_equal(a[:, 5], sample_field(cfg([0.05], 400).porosity, 77, 0.05, 5, 400, BED))
    for other in [(78, 0.05, 5), (77, 0.04, 5), (77, 0.05, 6)]:
        assert not np.array_equal(a[:, 5], sample_field(cfg([0.05], 400).porosity, *other, 400, BED)), other


def test_bed_rng_is_keyed_by_the_sigma_value():
    bits = int.from_bytes(np.float64(0.03).tobytes()[::-1], "big")
    expected = np.random.Generator(np.random.PCG64(np.random.SeedSequence(5, spawn_key=(0xBED, bits, 9))))
    assert np.array_equal(bed_rng(5, 0.03, 9).random(8), expected.random(8))
    assert not np.array_equal(bed_rng(5, 0.03, 9).random(8), realization_rng(5, 0, 9).random(8))
    for args in [(-1, 0.03, 0), (0, -0.01, 0), (0, float("nan"), 0), (0, 0.03, -1), (0, 0.03, 1.5)]:
        with pytest.raises(ValueError):
            bed_rng(*args)


@pytest.mark.parametrize("field_type", FIELD_TYPES)
def test_physical_sigma_zero_is_the_uniform_bed_and_consumes_nothing(field_type):
    rng = bed_rng(3, 0.0, 0)
    state = rng.bit_generator.state
    grains, rejections = sample_grains(rng, MEAN, 0.0, field_type, 1.0e-4, CORRELATION[field_type], BED)
    assert rejections == 0 and np.all(grains == MEAN) and rng.bit_generator.state == state


def test_physical_field_errors():
    por = _porosity("gaussian", 1.0e-4, 3.0e-4)
    per_cell = config_from_dict({}).porosity
    with pytest.raises(ValueError, match="grain_size is null"):
        sample_field(per_cell, 0, 0.03, 0, 200, BED)
    with pytest.raises(ValueError, match="after 3 attempts"):
        sample_field(_porosity("gaussian", 1.0e-4, 3.0e-4, bounds=(MEAN - 1e-6, MEAN + 1e-6)), 0, 0.03, 0, 200,
                     BED, max_attempts=3)
    with pytest.raises(ValueError, match="grains must have 160"):
        cell_averages(np.zeros(159), 1.0e-4, BED, 200)
    with pytest.raises(ValueError, match="shape"):
        grains_from_normals(np.zeros((2, 5)), MEAN, 0.03, "gaussian", 1.0e-4, 3.0e-4, BED)
    with pytest.raises(ValueError, match="correlation_length"):
        sample_grains(bed_rng(0, 0.03, 0), MEAN, 0.03, "exponential", 1.0e-4, None, BED)
    assert field_normals(per_cell, 200, BED) == 200
    assert field_normals(por, 200, BED) == normals_per_bed("gaussian", 1.0e-4, 3.0e-4, BED)
    assert normals_per_bed("white_noise", 1.0e-4, None, BED) == 160
    assert normals_per_bed("exponential", 1.0e-4, 3.0e-4, BED) == 321
