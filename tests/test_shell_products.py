"""The pipeline side of the pore-shell model (docs/hotspot_shell.md): its config keys, their solver parameters,
the NetCDF variables of the runaway record, the material-frame accumulators and the shell's heat audit (from a
synthetic solver result with known values), and their products (physics.md 6.8) on synthetic chunks whose
answers are closed forms."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
import xarray as xr

from pipeline.config import ConfigError, config_from_dict, load_config
from pipeline.products.reduce import reduce_sigma
from pipeline.products.summary import summarize
from pipeline.run.netcdf import run_variables, write_netcdf, write_variables, coordinates
from pipeline.run.parameters import cell_centres, output_times

from test_reduce import NX, R, T_END, T_IG, _cfg, _synthetic

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"


# --------------------------------------------------------------------------------------------------
# Config keys
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("override, key", [
    ("hotspot.model=shel", "hotspot.model"),
    ("hotspot.shell.nodes=2", "hotspot.shell.nodes"),
    ("hotspot.shell.nodes=16.0", "hotspot.shell.nodes"),
    ("hotspot.shell.stretch=0", "hotspot.shell.stretch"),
    ("reaction.heat=-1.0", "reaction.heat"),
    ("analysis.material_frame=1", "analysis.material_frame"),
])
def test_a_bad_value_is_one_line_naming_its_key(override, key):
    with pytest.raises(ConfigError) as info:
        config_from_dict({}, [override])
    assert len(info.value.errors) == 1 and info.value.errors[0].startswith(f"{key}: expected "), info.value.errors


def test_the_cli_refuses_a_bad_value_with_exit_2_and_one_line():
    r = subprocess.run([sys.executable, "-m", "pipeline.cli", "check-config", str(QUICK), "-s",
                        "hotspot.shell.nodes=2"], capture_output=True, text=True, cwd=ROOT)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "hotspot.shell.nodes: expected an integer >= 3" in lines[0], r.stderr


def test_the_model_and_the_material_frame_cannot_be_swept():
    for key, values in (("hotspot.model", "[closure, shell]"), ("analysis.material_frame", "[false, true]")):
        with pytest.raises(ConfigError) as info:
            config_from_dict({}, [f"sweep.{key}={values}"])
        assert info.value.errors[0].startswith(f"sweep.{key}: cannot be swept"), info.value.errors


def test_defaults_keep_the_closure_and_the_shell_keys_resolve():
    cfg = config_from_dict({})
    assert (cfg.hotspot.model, cfg.hotspot.shell.nodes, cfg.hotspot.shell.stretch) == ("closure", 16, 6.0)
    assert cfg.reaction.heat == 5.68e6 and cfg.analysis.material_frame is False
    cfg = config_from_dict({"hotspot": {"model": "shell", "shell": {"nodes": 24}}, "reaction": {"heat": 2.09e6}})
    assert (cfg.hotspot.shell.nodes, cfg.hotspot.shell.stretch, cfg.reaction.heat) == (24, 6.0, 2.09e6)
    assert config_from_dict(cfg.to_dict()) == cfg  # the resolved config reads back equal


def test_params_mapping():
    """The closure maps to the solver's defaults (today's behaviour: no shell, no reaction heat, no material
    accumulators); the shell keys map one to one."""
    from solver import state as S
    from solver.params import Params
    from pipeline.run.parameters import solver_params

    prm = solver_params(load_config(QUICK))
    defaults = Params._field_defaults
    for name in ("shell", "heat", "material"):
        assert getattr(prm, name) == defaults[name], name
    prm = solver_params(load_config(QUICK, ["hotspot.model=shell", "hotspot.shell.nodes=24", "hotspot.shell.stretch=4.5",
                                            "reaction.heat=2.0e6", "analysis.material_frame=true"]))
    assert (prm.shell, prm.shell_nodes, prm.shell_stretch, prm.heat, prm.material) == (
        S.HOTSPOT_MODELS["shell"], 24, 4.5, 2.0e6, 1)
    assert S.HOTSPOT_MODELS == {"closure": 0, "shell": 1}


# --------------------------------------------------------------------------------------------------
# NetCDF variables from a synthetic solver result
# --------------------------------------------------------------------------------------------------

NXQ, NR = 20, 3  # cells and realizations of the synthetic result


def _small(*sets):
    return load_config(QUICK, [f"grid.cells={NXQ}", "grid.length=0.002", "time.t_end=1.0e-5",
                               "time.output_interval=5.0e-6", "analysis.T_ig=[600.0, 650.0]", "analysis.probe.t=5.0e-6",
                               *sets])


def _out(cfg):
    """A solver result of NR realizations: realization 0 ran away in cell 7 at 3 us with the bed starting at cell 2,
    realization 1 never, realization 2 in cell 1 with the bed starting at cell 3 (injected material); material
    accumulators with distinct values per (threshold, cell, realization); a shell heat balance with a known
    residual."""
    from solver.integrate import TRACKED
    from pipeline.run.netcdf import saved_fields

    nx, nt, nT = cfg.grid.cells, output_times(cfg).size, len(cfg.analysis.T_ig)
    nf = len(saved_fields(cfg))
    idx = np.arange(nT * nx * NR, dtype=float).reshape(nT, nx, NR)
    ones = np.ones((nx, NR))
    return {
        "frames": np.full((nf, nt, nx, NR), 300.0), "time_above": 1e-9 * idx, "longest_above": 0.5e-9 * idx,
        "T_ps_max": 400.0 * ones, "E_hs_max": np.full(NR, 10.0), "T_ps_int": 300.0 * 1e-5 * ones,
        "rate_int": 1e-6 * ones, "bed_time": 1e-5 * ones, "status": np.zeros(NR, np.int32),
        "fail_cell": np.full(NR, -1, np.int64), "fail_time": np.full(NR, np.nan), "steps": np.full(NR, 100, np.int64),
        "energy_reset_skips": np.zeros(NR, np.int64), "totals0": np.ones((len(TRACKED), NR)),
        "totals1": np.ones((len(TRACKED), NR)), "boundary_flux": np.zeros((len(TRACKED), 2, NR)),
        "runaway_time": np.array([3.0e-6, np.nan, 4.0e-6]), "runaway_cell": np.array([7, -1, 1], np.int64),
        "runaway_bed_start": np.array([2, -1, 3], np.int64),
        "material_time_above": 2e-9 * idx, "material_T_ps_max": 500.0 + idx[0], "material_rate_int": 1e-3 * idx[1],
        "shell_heat_input": np.array([100.0, 200.0, 0.0]), "reaction_heat": np.array([10.0, 0.0, 0.0]),
        "shell_heat_content": np.array([105.0, 200.0, 0.0]), "shell_heat_outflow": np.array([5.0, 0.0, 0.0]),
    }


def test_runaway_record_by_hand():
    cfg = _small("hotspot.model=shell")
    d = run_variables(cfg, _out(cfg))
    dx = cfg.dx
    np.testing.assert_array_equal(d["runaway"][1], [1, 0, 1])
    assert d["runaway"][1].dtype == np.int8 and d["runaway"][2]["flag_meanings"] == "no_runaway runaway"
    np.testing.assert_array_equal(d["runaway_time"][1], [3.0e-6, np.nan, 4.0e-6])
    np.testing.assert_allclose(d["runaway_x"][1], [7.5 * dx, np.nan, 1.5 * dx], rtol=1e-15)
    # from the left face of the first bed cell (2 dx) to the centre of cell 7: 5.5 dx; into injected material: < 0
    np.testing.assert_allclose(d["runaway_depth"][1], [5.5 * dx, np.nan, -1.5 * dx], rtol=1e-14)
    assert d["runaway_time"][2]["units"] == "s" and d["runaway_depth"][2]["units"] == "m"
    # (content - input - reaction + outflow) / input: 0 for the first two, 0/tiny = 0 for an empty shell
    np.testing.assert_array_equal(d["shell_audit_residual"][1], [0.0, 0.0, 0.0])
    out = _out(cfg)
    out["shell_heat_content"] = np.array([104.0, 201.0, 1.0])
    r = run_variables(cfg, out)["shell_audit_residual"][1]
    assert r[0] == pytest.approx(-1.0 / 100.0) and r[1] == pytest.approx(1.0 / 200.0) and r[2] > 1e300
    assert "material_time_above" not in d  # analysis.material_frame is off
    out["runaway_bed_start"] = np.array([-1, -1, 3], np.int64)  # no bed material anywhere: no depth
    assert np.isnan(run_variables(cfg, out)["runaway_depth"][1][0])


def test_material_accumulators_are_labelled_in_the_order_of_the_eulerian_ones():
    cfg = _small("analysis.material_frame=true")
    out = _out(cfg)
    d = run_variables(cfg, out)
    # the same transposition as time_above: (T_ig, x, realization) -> (realization, x, T_ig)
    np.testing.assert_array_equal(d["material_time_above"][1], 2.0 * d["time_above"][1])
    assert d["material_time_above"][1][2, 5, 1] == out["material_time_above"][1, 5, 2]
    assert d["material_T_ps_max"][1][2, 5] == out["material_T_ps_max"][5, 2]
    assert d["material_rate_time_integral"][1][1, 4] == out["material_rate_int"][4, 1]
    assert {d[n][2]["units"] for n in ("material_time_above", "material_T_ps_max", "material_rate_time_integral")} == {
        "s", "K", "1"}
    assert "runaway" not in d and "shell_heat_input" not in d  # the closure writes no shell variables


def _write_synthetic_chunk(cfg, path):
    out = _out(cfg)
    coords = coordinates(cell_centres(cfg), output_times(cfg), np.asarray(cfg.analysis.T_ig, float))
    coords["realization"] = ("realization", np.arange(NR), {"standard_name": "realization", "units": "1",
                                                            "long_name": "realization index within its sigma"})
    from pipeline.run.netcdf import global_attrs

    write_variables(path, run_variables(cfg, out), coords, global_attrs(cfg, "synthetic shell run"), "float64")


def test_synthetic_shell_chunk_has_no_cf_findings(tmp_path):
    pytest.importorskip("compliance_checker.runner")
    from cfcheck import findings as _findings
    from compliance_checker.runner import CheckSuite

    CheckSuite().load_all_available_checkers()
    cfg = _small("hotspot.model=shell", "analysis.material_frame=true")
    path = tmp_path / "shell_chunk.nc"
    _write_synthetic_chunk(cfg, path)
    assert _findings(path, tmp_path) == []
    with xr.open_dataset(path) as ds:
        assert ds.material_time_above.dtype == np.float64 and ds.runaway.dtype == np.int8


# --------------------------------------------------------------------------------------------------
# Products
# --------------------------------------------------------------------------------------------------

FAILED = (4, 5)  # realization 4 ran away, then failed: excluded from P_runaway like from every product


def _ran(r):
    return r % 4 == 0


def _shell_chunks(cfg, sigma_index):
    """test_reduce's synthetic chunks plus a runaway record (realizations r % 4 == 0 ran away, at time (r + 1) us,
    depth (r + 1) 10 um) and material accumulators equal to the Eulerian ones."""
    ds = _synthetic(cfg, sigma_index, FAILED)
    r = np.arange(R)
    ran = _ran(r)
    ds["runaway"] = ("realization", ran.astype(np.int8))
    ds["runaway_time"] = ("realization", np.where(ran, (r + 1) * 1e-6, np.nan))
    ds["runaway_depth"] = ("realization", np.where(ran, (r + 1) * 1e-5, np.nan))
    ds["shell_audit_residual"] = ("realization", np.where(r % 2, 1e-15, -3e-15))
    ds["time_above"][..., 1] = 0.5 * ds["time_above"][..., 0]  # time above both thresholds (Fig. 9 draws 650 K)
    ds["material_time_above"] = ds["time_above"]
    ds["material_T_ps_max"] = ds["T_ps_max"]
    ds["material_rate_time_integral"] = ds["rate_time_integral"]
    # a mean step shorter than every positive time above: the material products' resolution floor (one step)
    # counts all of them
    pos = ds["time_above"].values[ds["time_above"].values > 0]
    ds["steps"] = ("realization", np.full(R, int(np.ceil(cfg.time.t_end / pos.min())) + 1, np.int64))
    return ds


def _wilson(k, n, z=scipy.stats.norm.ppf(0.975)):
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.fixture()
def shell_products(tmp_path):
    cfg = _cfg(**{"hotspot.model": "shell", "analysis.material_frame": "true"})
    products = []
    for s in range(2):
        chunk = tmp_path / f"s{s}.nc"
        write_netcdf(_shell_chunks(cfg, s), chunk, "float64")
        prod = tmp_path / f"prod_{s}.nc"
        write_netcdf(reduce_sigma(cfg, s, [chunk]), prod, "float64")
        products.append(prod)
    return cfg, products, tmp_path


def test_p_runaway_is_k_over_n_with_the_wilson_interval(shell_products):
    cfg, (p0, _), _ = shell_products
    ok = np.setdiff1d(np.arange(R), FAILED)
    k, n = int(_ran(ok).sum()), ok.size  # 9 of 38: 0, 8, 12, ..., 36
    assert (k, n) == (9, 38)
    lo, hi = _wilson(k, n)
    with xr.open_dataset(p0) as p:
        assert float(p.P_runaway) == k / n and int(p.n_runaway) == k and int(p.n_failed) == len(FAILED)
        assert float(p.P_runaway_lo) == pytest.approx(lo, rel=1e-12)
        assert float(p.P_runaway_hi) == pytest.approx(hi, rel=1e-12)
        assert float(p.shell_audit_residual_max) == 3e-15


def test_runaway_time_and_depth_distributions(shell_products):
    cfg, (p0, _), _ = shell_products
    ok = np.setdiff1d(np.arange(R), FAILED)
    events = ok[_ran(ok)]  # 0, 8, 12, ..., 36: times (r + 1) us
    with xr.open_dataset(p0) as p:
        # the median of the 9 event times is the 5th: realization 20, 21 us
        assert float(p.runaway_time_quantile.sel(quantile=0.5)) == pytest.approx(21e-6, rel=1e-12)
        assert float(p.runaway_depth_quantile.sel(quantile=0.5)) == pytest.approx(21e-5, rel=1e-12)
        assert int(p.runaway_time_n) == events.size
        # a reflected KDE on [0, inf): F rises from 0 to 1 over the grid, f integrates to F's increase
        g, f, F = (p[f"runaway_time_{s}"].values for s in ("grid", "pdf", "cdf"))
        assert g[0] >= 0 and np.all(np.diff(F) >= -1e-15) and F[-1] > 0.99
        assert np.trapezoid(f, g) == pytest.approx(F[-1] - F[0], abs=2e-3)
        assert p.runaway_time_pdf.attrs["units"] == "s-1" and p.runaway_depth_pdf.attrs["units"] == "m-1"
        # per realization that did not fail: NaN without a runaway
        samples = p.runaway_time_samples.values
        np.testing.assert_array_equal(np.isfinite(samples), _ran(ok))


def test_no_kde_below_two_events(tmp_path):
    cfg = _cfg(**{"hotspot.model": "shell"})
    ds = _shell_chunks(cfg, 0)
    one = (np.arange(R) == 8).astype(np.int8)
    ds["runaway"] = ("realization", one)
    ds["runaway_time"] = ("realization", np.where(one == 1, 9e-6, np.nan))
    chunk = tmp_path / "c.nc"
    write_netcdf(ds, chunk, "float64")
    p = reduce_sigma(cfg, 0, [chunk])
    assert float(p.P_runaway) == 1 / 38 and int(p.runaway_time_n) == 1
    assert np.isnan(p.runaway_time_pdf.values).all() and float(p.runaway_time_quantile.sel(quantile=0.9)) == 9e-6
    assert "time_above_material_pdf" not in p  # material frame off: no material products


def test_material_products_equal_the_eulerian_ones_on_identical_accumulators(shell_products):
    cfg, (p0, _), _ = shell_products
    with xr.open_dataset(p0) as p:
        for base, suffixes in (("time_above", ("_grid", "_pdf", "_cdf", "_quantile", "_n")),
                               ("fraction_any_above", ("", "_lo", "_hi", "_max_share", "_quantile")),
                               ("peak_T_ps", ("", "_lo", "_hi", "_tail_index", "_interval_reliable")),
                               ("rate_integral", ("", "_lo", "_hi", "_quantile")),
                               ("T_ps_max_mean", ("",)), ("rate_time_integral", ("",))):
            for suffix in suffixes:
                eulerian, material = base + suffix, base + "_material" + suffix
                np.testing.assert_array_equal(p[material].values, p[eulerian].values, err_msg=material)
                assert p[material].attrs.get("units") == p[eulerian].attrs.get("units"), material
        assert "material frame" in p.time_above_material_pdf.attrs["long_name"]


def test_summary_stacks_p_runaway_along_sigma(shell_products):
    cfg, products, tmp = shell_products
    s = summarize(cfg, products)
    assert s.P_runaway.dims == ("sigma",) and s.P_runaway_lo.dims == ("sigma",)
    np.testing.assert_array_equal(s.P_runaway.values, [9 / 38, 9 / 38])
    assert s.runaway_time_quantile.dims == ("sigma", "quantile")
    assert "runaway_time_pdf" not in s and "runaway_time_samples" not in s  # KDE and per-realization dims left out
    assert "fraction_any_above_material" in s


def test_reduce_refuses_chunks_without_the_variables_the_config_asks_for(tmp_path):
    from pipeline.errors import BadInput

    cfg = _cfg()
    chunk = tmp_path / "c.nc"
    write_netcdf(_synthetic(cfg, 0), chunk, "float64")
    for key in ("hotspot.model=shell", "analysis.material_frame=true"):
        c = _cfg(**dict([key.split("=")]))
        with pytest.raises(BadInput, match=key.split("=")[0] + ": the config asks for"):
            reduce_sigma(c, 0, [chunk])


def test_shell_products_and_summary_have_no_cf_findings(shell_products):
    pytest.importorskip("compliance_checker.runner")
    from cfcheck import findings as _findings
    from compliance_checker.runner import CheckSuite

    CheckSuite().load_all_available_checkers()
    cfg, products, tmp = shell_products
    summary = tmp / "summary.nc"
    write_netcdf(summarize(cfg, products), summary, "float64")
    found = {f.name: _findings(f, tmp) for f in (products[0], summary)}
    assert not any(found.values()), found


def test_figures_of_the_shell_and_material_products(shell_products):
    """The config asks for Fig. 8 and 9 (names.study_figures); Fig. 8 plots P_runaway = 9/38 at each CV_s with its
    Wilson interval, Fig. 9 the Eulerian and the material CDFs (equal here) of every sigma."""
    import matplotlib.pyplot as plt

    from pipeline.figures.names import FIGURES, study_figures
    from pipeline.figures.paper import fig8_runaway, fig9_material_residence, make_figures, open_study

    cfg, products, tmp = shell_products
    assert study_figures(cfg) == FIGURES + ("fig8_runaway.png", "fig9_material_residence.png")
    assert study_figures(_cfg()) == FIGURES
    summary = tmp / "summary.nc"
    write_netcdf(summarize(cfg, products), summary, "float64")
    written = make_figures(cfg, summary, products, tmp / "figs")
    assert [p.name for p in written] == [*study_figures(cfg), "captions.txt"]
    st = open_study(cfg, summary, products)
    fig, caption = fig8_runaway(st, tmp / "f8.png")
    ax_p = fig.axes[0]
    ys = [line.get_ydata() for line in ax_p.lines if len(line.get_ydata()) == 2]
    assert any(np.allclose(y, [9 / 38, 9 / 38]) for y in ys), ys
    lo, hi = _wilson(9, 38)
    bars = [seg for c in ax_p.collections for seg in c.get_segments()]
    assert any(np.isclose(seg[0][1], lo) and np.isclose(seg[1][1], hi) for seg in bars)
    plt.close(fig)
    fig, _ = fig9_material_residence(st, tmp / "f9.png")
    solid = [line for line in fig.axes[0].lines if line.get_linestyle() == "-"]
    dashed = [line for line in fig.axes[0].lines if line.get_linestyle() == "--"]
    assert len(solid) == len(dashed) == 2
    for a, b in zip(solid, dashed):
        np.testing.assert_array_equal(a.get_ydata(), b.get_ydata())
    plt.close(fig)


def test_material_values_below_one_step_do_not_count(tmp_path):
    """A carried time above below one mean step t_end/steps of its realization is the transport's mixing of a
    little hot solid into a cell (physics.md 6.8): cells holding only such values are not counted as above, so
    the counts and the fraction equal the Eulerian ones when the material frame adds nothing but such traces."""
    cfg = _cfg(**{"hotspot.model": "shell", "analysis.material_frame": "true"})
    ds = _shell_chunks(cfg, 0)
    floor = cfg.time.t_end / ds["steps"].values[0]
    ta = ds["time_above"].values
    trace = np.where(ta > 0, ta, np.where(np.arange(ta.shape[1])[None, :, None] % 3 == 0, 0.5 * floor, 0.0))
    assert (trace > 0).sum() > (ta > 0).sum()
    ds["material_time_above"] = (ds["time_above"].dims, trace)
    chunk = tmp_path / "c.nc"
    write_netcdf(ds, chunk, "float64")
    p = reduce_sigma(cfg, 0, [chunk])
    np.testing.assert_array_equal(p.time_above_material_n.values, p.time_above_n.values)
    np.testing.assert_array_equal(p.fraction_any_above_material.values, p.fraction_any_above.values)
    assert "one mean time step" in p.time_above_material_n.attrs["comment"]
