"""Subset simulation (pipeline.rare.subset, driven in memory by tests/subset_driver.py) against closed-form
probabilities, and the standard-normal -> alpha_s map (pipeline.run.fields.porosity_from_normals) against the
rejection sampler.

Truths are closed forms: a linear limit state g = sum(z)/sqrt(d) has P[g > beta] = Phi(-beta); a sum of
d exponential variables E_i = -log Phi(-z_i) ~ Exp(1) is Gamma(d, 1), P[g > t] = Q(d, t) (regularised
upper incomplete gamma). Both in d = 200 standard-normal dimensions.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats
from scipy.special import gammainccinv, log_ndtr

from pipeline.rare import subset as rare
from subset_driver import subset_simulation
from pipeline.run.fields import porosity_from_normals, sample_porosity

DIM = 200
REPS = 50
N = 1000
P0 = 0.1


def _linear(z):
    return z.sum(axis=1) / math.sqrt(DIM)


def _sum_exponentials(z):
    return -log_ndtr(-z).sum(axis=1)


CASES = {"linear": _linear, "sum_exponentials": _sum_exponentials}


def _threshold(case, beta):
    P = stats.norm.sf(beta)
    return (beta if case == "linear" else float(gammainccinv(DIM, P))), P


def _truth(case, t):
    return stats.norm.sf(t) if case == "linear" else float(stats.gamma.sf(t, DIM))


@pytest.fixture(scope="module")
def repetitions():
    """REPS independent subset simulations per (case, beta); cached for the checks below."""
    out = {}
    for case, g in CASES.items():
        for beta in (3, 4, 5):
            t, P = _threshold(case, beta)
            runs = []
            for r in range(REPS):
                rng = np.random.default_rng([2019, beta, r, len(case)])
                runs.append(subset_simulation(g, DIM, p0=P0, n=N, stop_threshold=t, rng=rng))
            out[case, beta] = (t, P, runs)
    return out


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("beta", [3, 4, 5])
def test_estimate_and_cov_against_closed_form(repetitions, case, beta):
    t, P, runs = repetitions[case, beta]
    est = [rare.estimate(levels, t) for levels in runs]
    p_hat = np.array([e.P for e in est])
    cov_hat = np.array([e.cov for e in est])
    # one run: within two estimated CoVs of the truth
    assert abs(p_hat[0] - P) <= 2 * cov_hat[0] * p_hat[0], (p_hat[0], P, cov_hat[0])
    # unbiased to within the sampling error of the mean of REPS runs (3 standard errors)
    observed_cov = p_hat.std(ddof=1) / p_hat.mean()
    assert abs(p_hat.mean() / P - 1) <= 3 * observed_cov / math.sqrt(REPS), (p_hat.mean() / P, observed_cov)
    # the Au-Beck CoV (chain correlation included, inter-level correlation not) within 30 % of the spread
    assert abs(cov_hat.mean() / observed_cov - 1) <= 0.3, (cov_hat.mean(), observed_cov)
    # coverage of the log-normal 95 % interval (nominal 0.95; 0.8 allows for the neglected correlation)
    covered = np.mean([e.lo <= P <= e.hi for e in est])
    assert covered >= 0.8, covered
    # runs: N + (levels - 1)(1 - p0)N, far fewer than plain Monte Carlo at the same CoV
    n_runs = sum(level.n_runs for level in runs[0])
    assert n_runs == N + (len(runs[0]) - 1) * round((1 - P0) * N)
    assert n_runs < (1 - P) / (P * cov_hat[0] ** 2) / 3


def test_one_run_gives_the_whole_curve(repetitions):
    """From the beta = 5 runs, P[g > t] at intermediate t (read from lower levels) is also covered."""
    _, _, runs = repetitions["linear", 5]
    for t in (1.0, 2.5, 3.5, 4.5):
        est = [rare.estimate(levels, t) for levels in runs]
        p_hat = np.array([e.P for e in est])
        P = _truth("linear", t)
        assert abs(p_hat.mean() / P - 1) <= 3 * p_hat.std(ddof=1) / p_hat.mean() / math.sqrt(REPS)
        assert np.mean([e.lo <= P <= e.hi for e in est]) >= 0.8


def test_chain_cov_closed_forms():
    """gamma = 0 for independent states; constant chains make the N_s states count as one (1 + gamma = N_s)."""
    rng = np.random.default_rng(3)
    ind = rng.random((2000, 10)) < 0.3
    p, d2, gamma = rare.chain_cov2(ind)
    assert abs(gamma) < 0.1
    assert d2 == pytest.approx((1 - p) / (ind.size * p) * (1 + gamma))
    const = np.repeat(rng.random((100, 1)) < 0.3, 10, axis=1)
    p, d2, gamma = rare.chain_cov2(const)
    assert gamma == pytest.approx(9.0)
    assert d2 == pytest.approx((1 - p) / (100 * p))


def test_seeded_streams_are_reproducible_and_chain_local():
    """The same seed gives identical levels; a chain's numbers do not depend on how many chains a level has."""
    g = _linear
    a = subset_simulation(g, DIM, p0=0.1, n=200, stop_threshold=3.0, streams=rare.SeededStreams(7, (1, 2)))
    b = subset_simulation(g, DIM, p0=0.1, n=200, stop_threshold=3.0, streams=rare.SeededStreams(7, (1, 2)))
    assert len(a) == len(b) and all(np.array_equal(x.g, y.g) for x, y in zip(a, b))
    s = rare.SeededStreams(7, (1, 2))
    assert np.array_equal(s.chains(2, 5, 3, 4)[3], s.chains(2, 40, 3, 4)[3])
    assert np.array_equal(s.level0(10, 4)[6], s.level0(7, 4)[6])


def test_thresholds_increase_and_levels_are_conditional():
    levels = subset_simulation(_linear, DIM, p0=0.1, n=500, stop_threshold=4.0, rng=np.random.default_rng(11))
    b = [lev.threshold for lev in levels]
    assert all(x < y for x, y in zip(b, b[1:]))
    for lev in levels[1:]:
        assert np.all(lev.g > lev.threshold)  # every chain state is in its conditional set
        assert 0.1 < lev.acceptance < 0.9


# --------------------------------------------------------------------------------------------------
# The map z -> alpha_s against the rejection sampler of pipeline.run.fields
# --------------------------------------------------------------------------------------------------

CELLS = 100
DX = 8e-5


def _rejection_fields(n, sigma, field_type, corr, bounds, seed=5):
    rng = np.random.default_rng(seed)
    return np.stack([sample_porosity(rng, CELLS, DX, 0.8, sigma, field_type, corr, bounds)[0] for _ in range(n)])


def _lag1(a):
    d = a - a.mean(axis=1, keepdims=True)
    return (d[:, 1:] * d[:, :-1]).sum(axis=1) / (d * d).sum(axis=1)


def _same_law(x, y, alpha=1e-3):
    """Two-sample Kolmogorov-Smirnov and Anderson-Darling both fail to reject at level alpha."""
    ks = stats.ks_2samp(x, y).pvalue
    with warnings.catch_warnings():  # the Anderson-Darling p-value is capped to [0.001, 0.25], with a warning
        warnings.simplefilter("ignore")
        ad = stats.anderson_ksamp([x, y]).pvalue
    return ks > alpha and ad > alpha, ks, ad


@pytest.mark.parametrize("field_type, corr", [("white_noise", None), ("exponential", 2 * DX),
                                               ("gaussian", 3 * DX)])
def test_map_matches_rejection_sampler(field_type, corr):
    """Marginals (pooled cells) and per-field lag-1 correlations agree with the rejection sampler.

    White noise: sigma = 0.1 with bounds (0.6, 0.95) truncates 2.3 % of the lower and 6.7 % of the upper
    tail per cell. Correlated fields are rejected whole, so a milder sigma = 0.06 keeps the rejection
    sampler fast (0.6 % of the upper tail per cell).
    """
    sigma = 0.1 if field_type == "white_noise" else 0.06
    bounds, n = (0.6, 0.95), 1500
    ref = _rejection_fields(n, sigma, field_type, corr, bounds)
    z = np.random.default_rng(6).standard_normal((3 * n if field_type != "white_noise" else n, CELLS))
    mapped, inside = porosity_from_normals(z, 0.8, sigma, field_type, corr, DX, bounds)
    mapped = mapped[inside][:n]
    assert mapped.shape[0] >= 500
    assert np.all((mapped >= bounds[0]) & (mapped <= bounds[1]))
    ok, ks, ad = _same_law(mapped[:, ::7].ravel(), ref[:, ::7].ravel())
    assert ok, ("marginal", ks, ad)
    ok, ks, ad = _same_law(_lag1(mapped), _lag1(ref))
    assert ok, ("lag-1 correlation", ks, ad)


def test_two_sample_test_detects_wrong_maps():
    """The same tests reject an untruncated white-noise map and a correlated field built from white noise."""
    sigma, bounds, n = 0.1, (0.6, 0.95), 1500
    ref = _rejection_fields(n, sigma, "white_noise", None, bounds)
    z = np.random.default_rng(6).standard_normal((n, CELLS))
    untruncated = 0.8 + sigma * z
    assert not _same_law(untruncated[:, ::7].ravel(), ref[:, ::7].ravel())[0]
    ref_exp = _rejection_fields(n, 0.06, "exponential", 2 * DX, bounds)
    white, _ = porosity_from_normals(z, 0.8, 0.06, "white_noise", None, DX, bounds)
    assert not _same_law(_lag1(white), _lag1(ref_exp))[0]


BED_LENGTH = CELLS * DX  # 8 mm: 80 grains of 100 um on the 100 cells


def _physical_porosity(field_type, corr, sigma, bounds):
    from pipeline.config import config_from_dict

    field = {"type": field_type, "grain_size": 1.0e-4, **({"correlation_length": corr} if corr else {})}
    return config_from_dict({"grid": {"length": BED_LENGTH, "cells": CELLS},
                             "porosity": {"mean": 0.8, "sigma": [sigma], "field": field, "bounds": list(bounds)}})


@pytest.mark.parametrize("field_type, corr", [("white_noise", None), ("exponential", 3.0e-4),
                                               ("gaussian", 3.0e-4)])
def test_map_matches_the_physical_sampler(field_type, corr):
    """Physical beds (100 um grains, cells of 80 um straddling them): the map of z (normals behind the
    grains) has the law of sample_field, per-grain rejection for white noise, whole-bed rejection for the
    correlated types: marginals and lag-1 correlations of the cell averages, as above."""
    from pipeline.run.fields import field_normals, sample_field

    sigma = 0.1 if field_type == "white_noise" else 0.06
    bounds, n = (0.6, 0.95), 1500
    cfg = _physical_porosity(field_type, corr, sigma, bounds)
    ref = np.stack([sample_field(cfg.porosity, 5, sigma, r, CELLS, BED_LENGTH) for r in range(n)])
    dim = field_normals(cfg.porosity, CELLS, BED_LENGTH)
    z = np.random.default_rng(6).standard_normal((3 * n if field_type != "white_noise" else n, dim))
    mapped, inside = porosity_from_normals(z, 0.8, sigma, field_type, corr, DX, bounds, grain_size=1.0e-4,
                                           length=BED_LENGTH, cells=CELLS)
    mapped = mapped[inside][:n]
    assert mapped.shape == (n, CELLS) if field_type == "white_noise" else mapped.shape[0] >= 500
    assert np.all((mapped >= bounds[0]) & (mapped <= bounds[1]))
    ok, ks, ad = _same_law(mapped[:, ::7].ravel(), ref[:, ::7].ravel())
    assert ok, ("marginal", ks, ad)
    ok, ks, ad = _same_law(_lag1(mapped), _lag1(ref))
    assert ok, ("lag-1 correlation", ks, ad)


def test_physical_map_rejects_a_per_cell_law():
    """The same tests tell the physical white-noise bed (grains of 100 um on 80 um cells: neighbours share
    grains) from white noise per cell."""
    sigma, bounds, n = 0.1, (0.6, 0.95), 1500
    ref = _rejection_fields(n, sigma, "white_noise", None, bounds)
    z = np.random.default_rng(6).standard_normal((n, 80))
    mapped, _ = porosity_from_normals(z, 0.8, sigma, "white_noise", None, DX, bounds, grain_size=1.0e-4,
                                      length=BED_LENGTH, cells=CELLS)
    assert not _same_law(_lag1(mapped), _lag1(ref))[0]


def test_solver_performance_maps_the_normals_of_a_physical_bed(tiny_cfg):
    """A physical bed's subset-simulation input has one entry per grain normal, not per cell, and maps to
    the bed the plain sampler would give for the same normals."""
    from pipeline.rare import study as rare_study
    from pipeline.config import config_from_dict
    from pipeline.run.fields import field_normals, grains_from_normals, cell_averages

    d = tiny_cfg.to_dict()
    d["porosity"]["field"] = {"type": "exponential", "correlation_length": 3.0e-4, "grain_size": 1.0e-4}
    cfg = config_from_dict(d)
    dim = field_normals(cfg.porosity, cfg.grid.cells, cfg.grid.length)
    assert dim == 2 * 160 + 1
    z = np.random.default_rng(1).standard_normal((4, dim))
    alpha, inside = rare_study.SolverPerformance(cfg, 0).fields(z)
    grains, inside2 = grains_from_normals(z, 0.8, 0.03, "exponential", 1.0e-4, 3.0e-4, cfg.grid.length)
    assert alpha.shape == (4, cfg.grid.cells) and np.array_equal(inside, inside2)
    assert np.array_equal(alpha, cell_averages(grains, 1.0e-4, cfg.grid.length, cfg.grid.cells))


def test_white_noise_map_tails_are_exact():
    """Inverse-CDF map: Phi(z) quantiles of the truncated normal, exact in both tails."""
    z = np.array([[-30.0, -8.0, -1.0, 0.0, 1.5, 8.0, 30.0]])
    a, inside = porosity_from_normals(z, 0.8, 0.05, "white_noise", None, DX, (0.55, 0.99))
    lo, hi = (0.55 - 0.8) / 0.05, (0.99 - 0.8) / 0.05
    expected = 0.8 + 0.05 * stats.truncnorm.ppf(stats.norm.cdf(z[0]), lo, hi)
    expected[-2:] = 0.8 + 0.05 * stats.truncnorm.isf(stats.norm.sf(z[0, -2:]), lo, hi)
    assert inside.all()
    np.testing.assert_allclose(a[0], expected, rtol=0, atol=1e-12)
    assert a[0, 0] == pytest.approx(0.55) and a[0, -1] == pytest.approx(0.99)
    assert np.all(np.diff(a[0]) >= 0)


# --------------------------------------------------------------------------------------------------
# On the solver (quick grid, a handful of runs)
# --------------------------------------------------------------------------------------------------

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny_cfg():
    from pipeline.config import load_config

    return load_config(ROOT / "configs" / "quick.yaml", [
        "rare_event.n_per_level=16", "rare_event.p0=0.25", "rare_event.max_levels=3",
        "rare_event.targets.T_ig=[600.0, 700.0, 800.0, 900.0, 1000.0, 1200.0, 1500.0, 2000.0, 3000.0]",
        "rare_event.targets.p_min=1.0e-9", "porosity.sigma=[0.03]"])


@pytest.fixture(scope="module")
def tiny_levels(tiny_cfg):
    from pipeline.rare import study as rare_study

    files = []
    prev = None
    for level in range(3):
        prev = rare_study.run_level(tiny_cfg, 0, level, prev)
        files.append(prev)
    return files


def test_performance_is_the_accumulator_of_the_monte_carlo_chunks(tiny_cfg):
    """g_T_ps_max of a plain-MC realization is the chunk file's T_ps_max, maximised over the bed, bit for bit."""
    from pipeline.rare import study as rare_study
    from pipeline.run.simulate import chunk_dataset

    ds = rare_study.plain_mc_dataset(tiny_cfg, 0, 3, 5)
    ch = chunk_dataset(tiny_cfg, 0, 0).isel(realization=slice(3, 8))
    np.testing.assert_array_equal(ds.g_T_ps_max.values, ch.T_ps_max.values.max(axis=1))
    assert np.all(ds.status.values == 0)


def test_levels_on_the_solver(tiny_cfg, tiny_levels):
    from pipeline.rare import study as rare_study

    last = tiny_levels[-1]
    L = last.sizes["level"]
    thr = last.threshold.values
    assert np.isneginf(thr[0]) and np.all(np.diff(thr) > 0)
    for i in range(1, L):  # every state of a level lies in its conditional set
        assert np.all(last.g.values[i] > thr[i])
    # the chosen performance is the T_ps_max one, recorded for every state
    np.testing.assert_array_equal(last.g.values, last.g_T_ps_max.values)
    assert list(last.n_runs.values[:L]) == [16] + [12] * (L - 1)
    # every level-0 field is the inverse-CDF map of its recorded z ... for the last level too
    perf = rare_study.SolverPerformance(tiny_cfg, 0)
    alpha, inside = perf.fields(last.z.values)
    assert inside.all() and np.all((alpha >= 0.55) & (alpha <= 0.99))
    for v in last.variables.values():
        assert "units" in v.attrs


def test_level_is_bit_identical_whatever_the_batching(tiny_cfg, tiny_levels, monkeypatch):
    from pipeline.rare import study as rare_study

    monkeypatch.setattr(rare_study, "BATCH", 5)
    again = rare_study.run_level(tiny_cfg, 0, 1, tiny_levels[0])
    np.testing.assert_array_equal(again.g.values, tiny_levels[1].g.values)
    np.testing.assert_array_equal(again.g_front_probe.values, tiny_levels[1].g_front_probe.values)
    np.testing.assert_array_equal(again.z.values, tiny_levels[1].z.values)


def test_product(tiny_cfg, tiny_levels, tmp_path):
    from pipeline.rare import study as rare_study
    from pipeline.run.netcdf import write_netcdf

    f = tmp_path / "level.nc"
    write_netcdf(tiny_levels[-1], f, "float64")
    prod = rare_study.rare_product(tiny_cfg, [f])
    P = prod.P.values[0]
    assert np.all(np.diff(P) <= 0) and np.all((P >= 0) & (P <= 1))
    ok = P > 0
    assert np.all(prod.P_lo.values[0][ok] <= P[ok]) and np.all(P[ok] <= prod.P_hi.values[0][ok])
    assert int(prod.n_runs.values[0]) == int(tiny_levels[-1].n_runs.values.sum())
    for name in ("P", "CoV", "P_lo", "P_hi", "n_runs", "level_threshold"):
        assert name in prod and "units" in prod[name].attrs
    assert prod.attrs["preset"] == "paper" and "rare_event" in prod.attrs["config"]


def test_rare_event_config_validation():
    from pipeline.config import ConfigError, config_from_dict

    cfg = config_from_dict({})
    assert cfg.rare_event.p0 == 0.1 and cfg.rare_event.n_per_level == 1000
    assert config_from_dict({"rare_event": None}).rare_event is None
    with pytest.raises(ConfigError) as info:
        config_from_dict({}, ["rare_event.p0=0.3", "rare_event.method=importance",
                              "rare_event.targets.T_ig=[700.0, 600.0]", "rare_event.max_levels=0"])
    errors = "\n".join(info.value.errors)
    assert "rare_event.n_per_level: expected an integer n with p0 n a positive integer dividing n" in errors
    assert "rare_event.method: expected one of 'subset', got 'importance'" in errors
    assert "rare_event.targets.T_ig: expected a non-empty list of floats > 0, strictly increasing" in errors
    assert "rare_event.max_levels: expected an integer >= 1, got 0" in errors


def test_rare_cli_bad_input_exits_2(tmp_path, capsys):
    from pipeline.cli import main

    cfg = str(ROOT / "configs" / "quick.yaml")
    assert main(["rare-level", cfg, "--sigma-index", "5", "--level", "0", "-o", str(tmp_path / "x.nc")]) == 2
    assert main(["rare-level", cfg, "--sigma-index", "0", "--level", "1", "-o", str(tmp_path / "x.nc")]) == 2
    assert main(["rare-level", cfg, "-s", "rare_event=null", "--sigma-index", "0", "--level", "0",
                 "-o", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err
    assert "--sigma-index: expected 0..1, got 5" in err and "--previous" in err
    assert not (tmp_path / "x.nc").exists()
