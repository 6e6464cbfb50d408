"""The convergence study as a product (`hotspots convergence`): structure of convergence.nc on a tiny study, its
probabilities, intervals, pathwise changes and observed orders recomputed from the per-realization and per-grid
values it stores, the order and Richardson rules on closed-form sequences, and one-line validation errors with
exit code 2."""
import math

import numpy as np
import pytest
import scipy.stats
import xarray as xr

from pipeline.cli import main
from reference.timeseries import exceedance_fraction

TINY = """
study: tiny_convergence
preset: paper
model: {flow: finite_rate, order: 2, limiter: minmod, cfl: 0.5, compaction: {mu_acc: 0.3, tau: null}}
grid: {length: 0.004, cells: 32}
time: {t_end: 8.0e-6, output_interval: 0.5e-6}
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}
porosity: {mean: 0.8, sigma: [0.02], field: {type: white_noise}, bounds: [0.55, 0.99]}
monte_carlo: {realizations: 8, chunk_size: 8, seed: 5}
analysis: {T_ig: [320.0, 400.0], probe: {x: auto, t: 6.0e-6, follow_front: true}}
convergence:
  cells: [32, 64, 128]
  rate_factors: [0.5, 2.0]
  mc_cells: [32, 64]
  mc_sigma: [0.02]
  mc_realizations: 8
"""


def test_convergence_product_has_the_contracted_dims_units_and_figure(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(TINY)
    out = tmp_path / "convergence.nc"
    fig = tmp_path / "convergence.png"
    assert main(["convergence", str(cfg), "-o", str(out), "--figure", str(fig)]) == 0
    assert fig.stat().st_size > 0
    ds = xr.open_dataset(out)
    assert {"cells", "flow", "rate_factor"} <= set(ds.excess.dims)
    assert list(ds.cells.values) == [32, 64, 128] and list(ds.flow.values) == ["kapila", "finite_rate"]
    for name, var in ds.data_vars.items():
        assert "units" in var.attrs, name
    assert ds.attrs["flow"] == "finite_rate" and ds.attrs["compaction_mu_acc"] == 0.3
    f0 = ds.excess.sel(flow="kapila").values
    np.testing.assert_array_equal(f0[:, 0], f0[:, 1])  # F0 does not depend on the F2 rate
    # a faster rate gives a narrower front
    w = ds.front_width.sel(flow="finite_rate").isel(cells=-1).values
    assert w[1] < w[0]
    assert ((ds.P_front >= 0) & (ds.P_front <= 1)).all() and (ds.P_front_lo <= ds.P_front_hi).all()
    _check_monte_carlo_against_the_stored_realizations(ds)
    _check_orders_against_the_stored_excess(ds)


def _check_monte_carlo_against_the_stored_realizations(ds):
    """P_front is the fraction of the realizations with a front whose front-following peak exceeds T_ig
    (counted here with the reference of tests/reference/timeseries.py), its interval the Wilson interval of
    that count (scipy's binomtest), and the pathwise changes are the paired differences of the stored
    per-realization values on the pair's two grids.  A count against another threshold, grid or flow, an
    interval of another count, or the change of the means in place of the mean absolute change break it."""
    T_ig = ds.T_ig.values
    peaks = ds.mc_front_peak.transpose("mc_cells", "flow", "sigma", "realization").values.astype(float)
    assert np.isfinite(peaks).any() and ds.sizes["realization"] == 8
    P = ds.P_front.transpose("mc_cells", "flow", "sigma", "T_ig").values
    lo = ds.P_front_lo.transpose("mc_cells", "flow", "sigma", "T_ig").values
    hi = ds.P_front_hi.transpose("mc_cells", "flow", "sigma", "T_ig").values
    for idx in np.ndindex(peaks.shape[:3]):
        g = peaks[idx]
        n = int(np.isfinite(g).sum())
        for q, thr in enumerate(T_ig):
            # the product stores float32: 1e-6
            assert P[idx + (q,)] == pytest.approx(exceedance_fraction(g, thr), abs=1e-6), (idx, thr)
            k = int((g[np.isfinite(g)] > thr).sum())
            ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
            assert lo[idx + (q,)] == pytest.approx(ci.low, abs=1e-6), (idx, thr)
            assert hi[idx + (q,)] == pytest.approx(ci.high, abs=1e-6), (idx, thr)
            assert lo[idx + (q,)] <= P[idx + (q,)] <= hi[idx + (q,)]
    assert 0 < P.max() and P.min() < 1  # the thresholds split the realizations somewhere
    for quantity in ("bed_peak", "front_peak"):
        g = ds[f"mc_{quantity}"]
        for pair in ds.mc_pair.values:
            coarse = g.sel(mc_cells=ds.mc_cells.values[list(ds.mc_cells.values).index(pair) - 1])
            d = (g.sel(mc_cells=pair) - coarse).values.astype(float)  # (flow, sigma, realization), paired
            both = np.isfinite(d)
            sel = dict(quantity=quantity, mc_pair=pair)
            np.testing.assert_array_equal(ds.pathwise_n.sel(**sel).transpose("flow", "sigma").values,
                                          both.sum(axis=-1))
            mean = np.where(both, d, 0.0).sum(axis=-1) / both.sum(axis=-1)
            np.testing.assert_allclose(ds.pathwise_mean.sel(**sel).transpose("flow", "sigma").values, mean,
                                       rtol=1e-5)
            mean_abs = np.where(both, np.abs(d), 0.0).sum(axis=-1) / both.sum(axis=-1)
            np.testing.assert_allclose(ds.pathwise_mean_abs.sel(**sel).transpose("flow", "sigma").values,
                                       mean_abs, rtol=1e-5)


def _check_orders_against_the_stored_excess(ds):
    """The observed order at the finest grid is log2 of the ratio of the stored excess's successive
    differences (NaN where they change sign), the Richardson estimate f3 + (f3 - f2)/(2^p - 1) where p > 0."""
    for flow in ds.flow.values:
        for rf in ds.rate_factor.values:
            f = ds.excess.sel(flow=flow, rate_factor=rf).values.astype(float)
            d1, d2 = f[0] - f[1], f[1] - f[2]
            p = math.log2(d1 / d2) if d1 * d2 > 0 else math.nan
            order = float(ds.excess_order.sel(flow=flow, rate_factor=rf).isel(cells=-1))
            rich = float(ds.excess_richardson.sel(flow=flow, rate_factor=rf))
            if math.isnan(p):
                assert math.isnan(order) and math.isnan(rich)
                continue
            assert order == pytest.approx(p, rel=1e-6)
            if p > 0:
                assert rich == pytest.approx(f[2] + (f[2] - f[1]) / (2 ** p - 1), rel=1e-6)
            else:
                assert math.isnan(rich)
            assert np.isnan(ds.excess_order.sel(flow=flow, rate_factor=rf).values[:2]).all()


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0, 2.7])
def test_observed_order_and_richardson_on_closed_forms(p):
    """f_k = f* + C 2^(-p k) on grids refined by 2: every triple gives the order p, Richardson from the two
    finest gives f*; a sequence whose differences change sign has no order, and no Richardson estimate."""
    from pipeline.studies.convergence import observed_order, richardson

    f_star, C = 412.5, -37.0
    f = f_star + C * 2.0 ** (-p * np.arange(5))
    order = observed_order(f)
    assert np.isnan(order[:2]).all()
    np.testing.assert_allclose(order[2:], p, rtol=1e-9)
    assert richardson(f, p) == pytest.approx(f_star, rel=1e-12)
    assert richardson(f[:3], order[2]) == pytest.approx(f_star, rel=1e-9)
    zigzag = np.array([400.0, 410.0, 405.0])
    assert math.isnan(observed_order(zigzag)[2])
    assert math.isnan(richardson(zigzag, observed_order(zigzag)[2])) and math.isnan(richardson(f, -1.0))


def test_bad_convergence_keys_are_one_line_errors(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(TINY.replace("cells: [32, 64, 128]", "cells: [32, 60]").replace("mc_realizations: 8",
                                                                                   "mc_realisations: 8"))
    assert main(["convergence", str(cfg), "-o", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert any("convergence.cells" in line for line in err)
    assert any("convergence.mc_realisations: unknown key" in line for line in err)
    assert not (tmp_path / "x.nc").exists()


def test_bad_compaction_keys_exit_2(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    study_only = TINY.split("\nconvergence:")[0]
    cfg.write_text(study_only.replace("mu_acc: 0.3, tau: null", "mu_acc: -1.0, tau: 0.0"))
    assert main(["check-config", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert any(line.startswith("config error: model.compaction.mu_acc") for line in err)
    assert any(line.startswith("config error: model.compaction.tau") for line in err)


def test_pathwise_changes_and_rates_on_a_closed_form():
    """g_l = 600 + 2^-l x_r (l = 0..3): g_l - g_(l-1) = -2^-l x_r, so E|.| halves and Var quarters per pair:
    observed rates exactly 1 and 2; NaN values are left out pairwise."""
    from pipeline.studies.convergence import pathwise_changes

    x = np.random.default_rng(0).standard_normal(50)
    g = np.array([600.0 + 2.0 ** -l * x for l in range(4)])
    g[2, 7] = np.nan
    out = pathwise_changes(g)
    keep = np.ones(50, bool)
    keep[7] = False
    np.testing.assert_allclose(out["mean_abs"], [np.abs(x).mean() / 2, np.abs(x[keep]).mean() / 4,
                                                 np.abs(x[keep]).mean() / 8], rtol=1e-12)
    assert list(out["n"]) == [50, 49, 49]
    np.testing.assert_allclose(out["mean_abs_rate"][2], 1.0, rtol=1e-12)
    np.testing.assert_allclose(out["var_rate"][2], 2.0, rtol=1e-12)
    assert np.isnan(out["mean_abs_rate"][0]) and np.isnan(out["var_rate"][0])
    np.testing.assert_allclose(out["var"][0], np.var(x, ddof=1) / 4, rtol=1e-12)


def test_paired_probability_change():
    """Indicators counted by hand: P per grid, the paired change and whether the coarser P is inside the
    finer grid's Wilson interval."""
    from pipeline.studies.convergence import paired_probability_change
    from pipeline.products.stats import wilson_interval

    g = np.array([[590.0, 605.0, 612.0, 640.0, np.nan], [601.0, 604.0, 615.0, 641.0, 630.0]])
    out = paired_probability_change(g, [600.0, 610.0])
    np.testing.assert_allclose(out["P"], [[3 / 4, 2 / 4], [5 / 5, 3 / 5]])
    lo, hi = wilson_interval(np.array([5, 3]), np.array([5, 5]))
    np.testing.assert_allclose(out["P_lo"][1], lo) and np.testing.assert_allclose(out["P_hi"][1], hi)
    np.testing.assert_allclose(out["change"][0], [1 / 4, 0.0])  # over the 4 realizations finite on both
    assert list(out["within"][0]) == [int(lo[0] <= 0.75 <= hi[0]), int(lo[1] <= 0.5 <= hi[1])]


def test_monte_carlo_part_alone_on_physical_beds(tmp_path):
    """deterministic: false, one flow: the product holds the pathwise variables, computed from its own
    per-realization values, and the figure is the pathwise one."""
    cfg = tmp_path / "c.yaml"
    text = (TINY.replace("field: {type: white_noise}", "field: {type: white_noise, grain_size: 1.0e-4}")
            .replace("follow_front: true}", "follow_front: true, front_window: 5.0e-4}")
            .replace("mc_cells: [32, 64]", "mc_cells: [32, 64, 128]\n  deterministic: false\n"
                     "  mc_flows: [finite_rate]"))
    cfg.write_text(text)
    out, fig = tmp_path / "pathwise.nc", tmp_path / "pathwise.png"
    assert main(["convergence", str(cfg), "-s", "convergence.mc_realizations=6", "-o", str(out), "--figure",
                 str(fig)]) == 0
    assert fig.stat().st_size > 0
    ds = xr.open_dataset(out)
    assert "excess" not in ds and list(ds.flow.values) == ["finite_rate"] and ds.sizes["realization"] == 6
    assert list(ds.mc_pair.values) == [64, 128] and ds.attrs["bed_depends_on_grid"] == 0
    g = ds.mc_bed_peak.sel(flow="finite_rate", sigma=0.02).values.astype(float)  # (mc_cells, realization)
    assert np.isfinite(g).all()
    d = np.abs(g[1:] - g[:-1]).mean(axis=1)
    np.testing.assert_allclose(ds.pathwise_mean_abs.sel(quantity="bed_peak", flow="finite_rate", sigma=0.02), d,
                               rtol=1e-5)
    P = ds.P_peak.sel(quantity="bed_peak", flow="finite_rate", sigma=0.02).values
    np.testing.assert_allclose(P, [(g[i][:, None] > ds.T_ig.values).mean(axis=0) for i in range(3)], rtol=1e-6)
    assert (ds.P_peak_lo <= ds.P_peak + 1e-6).all() and (ds.P_peak <= ds.P_peak_hi + 1e-6).all()


def test_monte_carlo_part_applies_the_failure_rule(tmp_path, monkeypatch):
    """physics.md 6.7 in the convergence study: a failed realization (injected, tests/faults.py) is left out of
    the estimates and counted; more failures than monte_carlo.max_failed_fraction raise NumericalFailure."""
    from faults import INJECT_ENV

    from pipeline.errors import NumericalFailure
    from pipeline.studies.convergence import load_study, mc_row

    (tmp_path / "c.yaml").write_text(TINY)
    monkeypatch.setenv(INJECT_ENV, "0:3")
    cfg, _ = load_study(tmp_path / "c.yaml", ["monte_carlo.max_failed_fraction=0.2"])
    row = mc_row(cfg, 32, "kapila", 0.02, 8)
    assert row["n_failed"] == 1 and row["n_ok"] == 7
    assert np.isnan(row["front_peak"][3]) and np.isnan(row["bed_peak"][3])
    assert np.isfinite(row["bed_peak"][[0, 1, 2, 4, 5, 6, 7]]).all()
    cfg, _ = load_study(tmp_path / "c.yaml", ["monte_carlo.max_failed_fraction=0.1"])  # 1 of 8 > 0.1
    with pytest.raises(NumericalFailure, match="1 of 8 realizations failed in the convergence study"):
        mc_row(cfg, 32, "kapila", 0.02, 8)


def test_shell_part_runs_every_grid_node_count_and_velocity(tmp_path):
    """The pore-shell part: one run per (velocity, grid, radial nodes); 200 m/s drives the shells into runaway on
    every grid and resolution, 60 m/s on none; the finest-pair changes are those of the stored excess; with the
    study on the shell model the Monte Carlo part reports P[runaway] with its Wilson interval (scipy's binomtest)."""
    text = (TINY.replace("analysis:", "hotspot: {model: shell}\nanalysis:")
            .replace("  mc_realizations: 8\n", "  mc_realizations: 8\n  deterministic: false\n  shell_cells: [32, 64]\n"
                     "  shell_nodes: [4, 8]\n  shell_velocities: [60.0, 200.0]\n"))
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    out, fig = tmp_path / "convergence.nc", tmp_path / "shell.png"
    assert main(["convergence", str(cfg), "-o", str(out), "--shell-figure", str(fig)]) == 0
    assert fig.stat().st_size > 0
    ds = xr.open_dataset(out)
    assert ds.shell_excess.dims == ("shell_velocity", "shell_cells", "shell_nodes")
    assert list(ds.shell_nodes.values) == [4, 8] and list(ds.shell_velocity.values) == [60.0, 200.0]
    t_run = ds.shell_runaway_time
    assert np.isnan(t_run.sel(shell_velocity=60.0)).all()
    assert np.isfinite(t_run.sel(shell_velocity=200.0)).all() and (t_run.sel(shell_velocity=200.0) > 0).all()
    e = ds.shell_excess.values
    np.testing.assert_allclose(ds.shell_excess_change_finest_grid.values, (e[:, -1] - e[:, -2]) / e[:, -1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ds.shell_excess_change_finest_nodes.values, (e[:, :, -1] - e[:, :, -2]) / e[:, :, -1],
                               rtol=1e-5, atol=1e-6)
    n = 8 - ds.mc_failed.values
    k = np.rint(ds.P_runaway.values * n).astype(int)
    np.testing.assert_allclose(k / n, ds.P_runaway.values)
    for kk, nn, lo, hi in zip(k.ravel(), n.ravel(), ds.P_runaway_lo.values.ravel(), ds.P_runaway_hi.values.ravel()):
        ci = scipy.stats.binomtest(int(kk), int(nn)).proportion_ci(method="wilson")
        assert lo == pytest.approx(ci.low, abs=1e-6) and hi == pytest.approx(ci.high, abs=1e-6)  # stored as float32
