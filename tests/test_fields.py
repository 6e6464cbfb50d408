"""Tests of the random initial porosity fields (physics.md 6.2, design.md 6)."""
import math

import numpy as np
import pytest
import scipy.stats

from pipeline.fields import FIELD_TYPES, realization_rng, sample_porosity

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
