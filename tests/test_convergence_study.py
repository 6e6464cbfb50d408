"""The convergence study as a product (`hotspots convergence`): structure of convergence.nc on a tiny study,
and one-line validation errors with exit code 2."""
import numpy as np
import xarray as xr

from pipeline.cli import main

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
