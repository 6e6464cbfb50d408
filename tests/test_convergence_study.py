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
