"""Config options that reach the solver and the products, each checked against a property it must have:
correlated porosity fields through a chunk run, the ``physical`` preset, ``reaction.prefactor``, a numeric
``analysis.probe.x``, ``analysis.probe.follow_front: false`` and ``hotspots simulate --realization``."""
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from flowcases import run
from pipeline.cli import main
from pipeline.config import load_config
from pipeline.products.reduce import reduce_sigma
from pipeline.run.netcdf import write_netcdf
from pipeline.run.simulate import chunk_dataset

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
SMALL = ["monte_carlo.realizations=6", "monte_carlo.chunk_size=3", "grid.cells=40", "time.t_end=10.0e-6",
         "time.output_interval=2.0e-6", "analysis.probe.t=6.0e-6", "porosity.sigma=[0.03]"]


@pytest.mark.parametrize("field, corr", [("exponential", lambda dx, ell: math.exp(-dx / ell)),
                                         ("gaussian", lambda dx, ell: math.exp(-dx * dx / (ell * ell)))])
def test_correlated_fields_through_the_solver(field, corr):
    """A chunk run with a correlated porosity field (physics.md 6.2): the solver starts from that field (the
    t = 0 frame is alpha_s_initial; the relaxation of a bed at uniform pressure leaves alpha_s alone) and,
    on the fixed lab-frame grid, leaves it untouched ahead of the front (physics.md 4.5), while the field has
    the covariance's lag-1 correlation (exp(-dx/l) or exp(-dx^2/l^2); 0 for white noise).  A chunk path that
    drops the field type (white noise) or the correlation length, or a solver that smears the bed before the
    wave arrives, fails."""
    ell = 1.0e-3
    cfg = load_config(QUICK, SMALL + ["grid.cells=100", "monte_carlo.realizations=24", "monte_carlo.chunk_size=24",
                                      f"porosity.field={{type: {field}, correlation_length: {ell}}}",
                                      "output.fields=[alpha_s, p, T_ps]", "output.dtype=float64"])
    ds = chunk_dataset(cfg, 0, 0)
    assert (ds.status.values == 0).all()
    a0 = ds.alpha_s_initial.values  # (realization, x)
    frames = ds.alpha_s.transpose("realization", "x", "t").values
    np.testing.assert_allclose(frames[:, :, 0], a0, rtol=0, atol=1e-13)
    # lag-1 correlation over the ensemble (24 x 99 pairs): within 0.1 of the covariance's value
    d = a0 - cfg.porosity.mean
    rho1 = float((d[:, :-1] * d[:, 1:]).mean() / (d * d).mean())
    assert rho1 == pytest.approx(corr(cfg.dx, ell), abs=0.1), rho1
    # well ahead of the front at t_end (358 m/s * 10 us = 3.6 mm; cells beyond 8 mm) the bed is at rest and
    # its field is not smeared: changes below 1e-9 (the numerical precursor decays exponentially ahead of the
    # front), against 0.03 for the field itself and O(0.01) for a field advected through a piston-frame grid
    ahead = ds.x.values > 8e-3
    assert np.abs(frames[:, ahead, -1] - frames[:, ahead, 0]).max() < 1e-9


def _chunk_pair(sets, fields):
    """The first chunk of the same bed under configs/paper.yaml and configs/physical.yaml (small grid)."""
    over = SMALL + [f"output.fields=[{', '.join(fields)}]", "output.dtype=float64", "time.t_end=8.0e-6"]
    out = []
    for f in ("paper.yaml", "physical.yaml"):
        cfg = load_config(ROOT / "configs" / f, over + sets)
        out.append((cfg, chunk_dataset(cfg, 0, 0)))
    return out


def test_physical_preset_is_the_paper_study_with_A_scaled():
    """The ``physical`` preset (physics.md 11) differs from ``paper`` only in A (2000 vs 3.0e4 J/kg) and the
    thresholds.  In F0 B_s does not act on the flow, so the flow is bit-identical, and both E_hs and
    T_ps - T_c scale exactly with A (the flux balance and the shell average both scale with A, so the layer
    thickness does not change): the ratio is 15.  The physical preset is energy-consistent (E_hs below
    u_p^2/2 = 1800 J/kg), the paper preset is flagged.  A preset that loses A, B_s leaking into the flow, or
    an energy-budget flag on the wrong side fails."""
    (cp, paper), (cf, phys) = _chunk_pair([], ["alpha_s", "p", "T_ps", "E_hs"])
    assert paper.attrs["preset"] == "paper" and phys.attrs["preset"] == "physical"
    assert cp.configuration_energy.A / cf.configuration_energy.A == 15.0
    for v in ("alpha_s", "p"):
        np.testing.assert_array_equal(paper[v].values, phys[v].values, err_msg=v)
    hot = paper.E_hs.values > 1e-3
    assert hot.sum() > 50
    np.testing.assert_allclose(paper.E_hs.values[hot] / phys.E_hs.values[hot], 15.0, rtol=1e-10)
    from test_hotspot import T_core  # the solid Hugoniot temperature from the Rankine-Hugoniot energy jump

    T_c = T_core(paper.p.values)
    heated = (paper.T_ps.values - T_c) > 1e-3
    assert heated.sum() > 50
    ratio = (paper.T_ps.values - T_c)[heated] / (phys.T_ps.values - T_c)[heated]
    np.testing.assert_allclose(ratio, 15.0, rtol=1e-6)
    assert (phys.E_hs_max.values < 1800.0).all() and (phys.energy_budget_exceeded.values == 0).all()
    assert (paper.energy_budget_exceeded.values == (paper.E_hs_max.values > 1800.0)).all()


def test_solid_mass_fraction_prefactor():
    """``reaction.prefactor: solid_mass_fraction`` (physics.md 6.1): the rate with Y_s and the rate with Y_g sum to
    Z exp(-T*/T_ps) computed here from the T_ps field (Y_s + Y_g = 1), and the reaction is not fed back
    (Q_R = 0): the flow and T_ps are bit-identical.  A switch that is ignored (the two rates equal) or a rate
    that feeds back fails."""
    opts = dict(configuration_energy__A="3.0e4", time__t_end="10.0e-6", time__output_interval="2.0e-6",
                analysis__probe__t="6.0e-6")
    gas = run("hmx_air_compaction", **opts)
    solid = run("hmx_air_compaction", reaction__prefactor="solid_mass_fraction", **opts)
    for v in ("alpha_s", "p", "u", "T_ps", "E_hs"):
        np.testing.assert_array_equal(gas[v].values, solid[v].values, err_msg=v)
    T = gas.T_ps.values
    total = 5e19 * np.exp(-2.65e4 / T)
    np.testing.assert_allclose(gas.rate.values + solid.rate.values, total, rtol=1e-12)
    assert (solid.rate.values > 1000 * gas.rate.values).all()  # Y_s ~ 0.9998 against Y_g ~ 1.5e-4


@pytest.fixture(scope="module")
def small_chunks(tmp_path_factory):
    d = tmp_path_factory.mktemp("chunks")
    cfg = load_config(QUICK, SMALL)
    files = []
    for c in range(cfg.n_chunks()):
        files.append(d / f"chunk_{c}.nc")
        write_netcdf(chunk_dataset(cfg, 0, c), files[-1])
    return d, files


def _reduce(d, files, sets, name):
    cfg = load_config(QUICK, SMALL + sets)
    out = d / name
    write_netcdf(reduce_sigma(cfg, 0, files), out, "float64")
    return xr.load_dataset(out)


def test_numeric_probe_position(small_chunks):
    """``analysis.probe.x`` as a number (m): the probe is the cell centre nearest to it, whatever the front, and
    its samples are T_ps of every realization there at t_h.  x = 1.3 mm on 40 cells of 0.4 mm is cell 3
    (centre 1.4 mm); the automatic probe sits on the front (~2 mm at 6 us).  A numeric x that is ignored
    (the automatic probe used) or rounded to the wrong cell fails."""
    d, files = small_chunks
    auto = _reduce(d, files, [], "auto.nc")
    fixed = _reduce(d, files, ["analysis.probe.x=0.0013"], "fixed.nc")
    assert float(fixed.x_h) == pytest.approx(3.5 * 0.016 / 40, rel=1e-12)
    assert float(auto.x_h) != float(fixed.x_h)
    with xr.open_mfdataset(files, combine="nested", concat_dim="realization") as ch:
        k_h = int(np.argmin(np.abs(ch.t.values - 6e-6)))
        expected = ch.T_ps.isel(x=3, t=k_h).values.astype(float)
    np.testing.assert_array_equal(fixed.probe_samples.values, expected)
    assert float(fixed.t_h) == pytest.approx(6e-6, rel=1e-9)


def test_follow_front_false_drops_only_the_front_products(small_chunks):
    """``analysis.probe.follow_front: false``: no front-following products, every other product unchanged bit for
    bit.  A flag that is ignored, or that changes the fixed-point probe, fails."""
    d, files = small_chunks
    on = _reduce(d, files, [], "on.nc")
    off = _reduce(d, files, ["analysis.probe.follow_front=false"], "off.nc")
    front = {v for v in on.data_vars if v.startswith("front_")}
    assert "front_samples" in front and not {v for v in off.data_vars if v.startswith("front_")}
    assert set(off.data_vars) == set(on.data_vars) - front
    for v in off.data_vars:
        np.testing.assert_array_equal(off[v].values, on[v].values, err_msg=v)


def test_simulate_one_realization_equals_its_chunk(small_chunks, tmp_path, capsys):
    """``hotspots simulate --sigma-index 0 --realization 4`` runs the same field and gives the same bits as
    realization 4 inside its chunk (chunk 1 of 3 realizations): seeds by (sigma, realization), not by the
    position in a batch.  A field seeded differently (say by the chunk or with the indices swapped) fails."""
    d, files = small_chunks
    out = tmp_path / "r4.nc"
    args = ["simulate", str(QUICK), "--sigma-index", "0", "--realization", "4", "-o", str(out)]
    for s in SMALL:
        args += ["-s", s]
    assert main(args) == 0
    capsys.readouterr()
    with xr.open_dataset(out) as one, xr.open_dataset(files[1]) as chunk:
        four = chunk.sel(realization=4)
        assert int(one.attrs["realization"]) == 4
        for v in ("alpha_s", "p", "T_ps", "rate", "time_above", "longest_above", "T_ps_max", "status", "steps",
                  "E_hs_max"):
            # 1-D variables of a single run are stored in float64, their (realization, x) versions in float32
            mine = one[v].transpose(*four[v].dims).values.astype(four[v].dtype)
            np.testing.assert_array_equal(mine, four[v].values, err_msg=v)
        other = chunk.sel(realization=3)
        assert not np.array_equal(one.alpha_s.values[:, 0], other.alpha_s.transpose("x", "t").values[:, 0])
