"""Reductions on synthetic chunk files whose answers are known in closed form (physics.md 6.4)."""
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.config import load_config
from pipeline.products.reduce import reduce_sigma
from pipeline.products.summary import summarize
from pipeline.run.netcdf import write_netcdf

ROOT = Path(__file__).resolve().parents[1]
R, NX, NT = 40, 20, 11
T_END = 10e-6
T_IG = [600.0, 650.0]
N_INJ = 2  # cells 0, 1 hold material injected through the piston face (inflow_fraction = 1) in every frame


def _cfg(**extra):
    sets = [f"monte_carlo.realizations={R}", "monte_carlo.chunk_size=25", f"grid.cells={NX}", "grid.length=0.002",
            f"time.t_end={T_END}", f"time.output_interval={T_END / (NT - 1)}", f"analysis.T_ig={T_IG}",
            "analysis.probe.t=5.0e-6", "porosity.sigma=[0.03, 0.05]", "monte_carlo.max_failed_fraction=0.1"]
    return load_config(ROOT / "configs" / "quick.yaml", sets + [f"{k}={v}" for k, v in extra.items()])


def _synthetic(cfg, sigma_index, failed=(), T_injected=5000.0):
    """Front in cell 2 + k at frame k; T_ps = 300 + 10 r on the front cell of realization r, 300 K elsewhere
    in the bed, ``T_injected`` in the injected cells 0, 1 (which no statistic may see).  Accumulators as the
    solver leaves them: nothing in the injected cells, bed_time = t_end elsewhere; realization r has
    int T_ps dt = (300 + r) bed_time and int Rdot dt = 1e-3 (r + 1) bed_time in every bed cell."""
    x = (np.arange(NX) + 0.5) * cfg.dx
    t = np.linspace(0, T_END, NT)
    a = np.full((R, NX, NT), 0.8)
    T = np.full((R, NX, NT), 300.0)
    for k in range(NT):
        a[:, : 2 + k, k] = 0.97
        a[:, 2 + k, k] = 0.86  # partly compacted front cell: the mean front lies 0.77 dx past cell 1 + k
        T[:, 2 + k, k] = 300.0 + 10.0 * np.arange(R)
    T_max = T.max(axis=2)
    T[:, :N_INJ, :] = T_injected
    f = np.zeros((R, NX, NT))
    f[:, :N_INJ, :] = 1.0
    rate = 1e-3 * T
    bt = np.full((R, NX), T_END)
    bt[:, :N_INJ] = 0.0
    r_col = np.arange(R)[:, None]
    # residence accumulators: realization r spends r * 1e-7 s above the first threshold in each of cells 0..9
    ta = np.zeros((R, NX, len(T_IG)))
    ta[:, N_INJ:10, 0] = (np.arange(R) * 1e-7)[:, None]
    la = 0.5 * ta
    status = np.zeros(R, dtype=np.int32)
    for r in failed:
        status[r] = 1
        a[r] = T[r] = rate[r] = f[r] = np.nan
    ds = xr.Dataset(
        {"alpha_s": (("realization", "x", "t"), a, {"units": "1"}),
         "T_ps": (("realization", "x", "t"), T, {"units": "K"}),
         "rate": (("realization", "x", "t"), rate, {"units": "s-1"}),
         "time_above": (("realization", "x", "T_ig"), ta, {"units": "s"}),
         "longest_above": (("realization", "x", "T_ig"), la, {"units": "s"}),
         "inflow_fraction": (("realization", "x", "t"), f, {"units": "1"}),
         "T_ps_max": (("realization", "x"), T_max, {"units": "K"}),
         "T_ps_time_integral": (("realization", "x"), (300.0 + r_col) * bt, {"units": "K s"}),
         "rate_time_integral": (("realization", "x"), 1e-3 * (r_col + 1.0) * bt, {"units": "1"}),
         "bed_time": (("realization", "x"), bt, {"units": "s"}),
         "E_hs_max": (("realization",), np.full(R, 100.0), {"units": "J kg-1"}),
         # each realization's flag as the run writes it (netcdf.diagnostic_variables); the last one set
         "energy_budget_exceeded": (("realization",), (np.arange(R) == R - 1).astype(np.int8), {"units": "1"}),
         "alpha_s_initial": (("realization", "x"), a[:, :, 0], {"units": "1"}),
         "rejections": (("realization",), np.zeros(R, dtype=np.int64), {"units": "1"}),
         "status": (("realization",), status, {"units": "1"})},
        coords={"realization": np.arange(R), "x": x, "t": t, "T_ig": T_IG,
                "sigma": cfg.porosity.sigma[sigma_index], "sigma_index": sigma_index},
        attrs={"preset": "synthetic"})
    return ds


@pytest.fixture()
def files(tmp_path):
    cfg = _cfg()
    out = []
    for s, failed in ((0, ()), (1, (39,))):
        ds = _synthetic(cfg, s, failed)
        chunk = []
        for c, sl in enumerate((slice(0, 25), slice(25, R))):
            f = tmp_path / f"s{s}_c{c}.nc"
            write_netcdf(ds.isel(realization=sl), f, "float64")
            chunk.append(f)
        prod = tmp_path / f"prod_{s}.nc"
        write_netcdf(reduce_sigma(cfg, s, chunk), prod, "float64")
        out.append(prod)
    return cfg, out, tmp_path


def test_probe_exceedance_and_front(files):
    cfg, (p0, p1), _ = files
    with xr.open_dataset(p0) as p:
        assert float(p.t_h) == pytest.approx(5e-6)
        assert float(p.x_h) == pytest.approx((7 + 0.5) * cfg.dx)  # front cell 2 + 5 at frame 5
        # T = 300 + 10 r > 600 for r = 31..39 (9 of 40); > 650 for r = 36..39 (4)
        np.testing.assert_allclose(p.probe_exceedance.values, [9 / 40, 4 / 40])
        np.testing.assert_allclose(p.front_exceedance.values, [9 / 40, 4 / 40])
        assert (p.probe_exceedance_lo <= p.probe_exceedance).all() and (p.probe_exceedance <= p.probe_exceedance_hi).all()
        # one cell ahead of the front nothing is hot
        assert float(p.probe_offset_exceedance.sel(offset=1)[0]) == 0.0
        # ensemble exceedance field: only the front cell at each frame
        ex = p.exceedance.sel(T_ig=600.0).values
        assert ex[7, 5] == pytest.approx(9 / 40) and ex[8, 5] == 0 and ex[7, 6] == 0
        assert p.mean_T_ps.values[7, 5] == pytest.approx(300 + 10 * np.arange(R).mean())
        # the injected cells hold no bed material: no mean, no exceedance there (NaN, not 5000 K)
        assert np.isnan(p.mean_T_ps.values[:N_INJ]).all() and np.isnan(ex[:N_INJ]).all()
        assert np.nanmax(p.mean_T_ps.values) < 1000.0
        # the KDE points are the coordinate of the PDF, the realizations that did not fail are named
        assert p.probe_pdf.dims == ("probe_T_grid",) and "probe_T_grid" in p.coords
        np.testing.assert_array_equal(p.realization_ok.values, np.arange(R))
    with xr.open_dataset(p1) as p:  # realization 39 failed: excluded and counted
        assert int(p.n_failed) == 1 and int(p.probe_n) == 39
        np.testing.assert_allclose(p.probe_exceedance.values, [8 / 39, 3 / 39])
        np.testing.assert_array_equal(p.realization_ok.values, np.arange(R - 1))


def test_space_time_means_come_from_the_exact_integrals(files):
    """mean_T_ps_spacetime and mean_rate_spacetime are sum_x int f dt / sum_x bed_time per realization,
    averaged over realizations (not the frame average: the frames here average to other values), with the
    heavy-tail diagnostics of every ensemble mean."""
    cfg, (p0, _), _ = files
    with xr.open_dataset(p0) as p:
        r = np.arange(R)
        assert float(p.mean_T_ps_spacetime) == pytest.approx(300.0 + r.mean(), rel=1e-12)
        assert float(p.mean_rate_spacetime) == pytest.approx(1e-3 * (r + 1).mean(), rel=1e-12)
        assert float(p.mean_rate_spacetime_max_share) == pytest.approx(R / (R * (R + 1) / 2), rel=1e-12)
        assert float(p.rate_integral) == pytest.approx(1e-3 * (r + 1).mean() * T_END * (NX - N_INJ) * cfg.dx, rel=1e-12)
        np.testing.assert_allclose(p.mean_rate_spacetime_quantile.values, np.quantile(1e-3 * (r + 1), [0.5, 0.9, 0.99]))
        # values 1..40: no heavy tail, the interval is reliable
        assert float(p.mean_rate_spacetime_tail_index) > 2 and int(p.mean_rate_spacetime_interval_reliable) == 1
        # peak T_ps of a realization: its hottest bed cell over every step, 300 + 10 r (not 5000 K)
        np.testing.assert_allclose(p.peak_T_ps_quantile.values, np.quantile(300.0 + 10 * r, [0.5, 0.9, 0.99]))
        assert p.mean_rate_spacetime.attrs["cell_methods"] == "realization: mean"
        assert "mean_rate_spacetime_lo" in p.mean_rate_spacetime.attrs["ancillary_variables"].split()


def test_no_statistic_sees_the_injected_material(tmp_path):
    """The same bed with other values in the injected cells gives the same products, bit for bit."""
    cfg = _cfg()
    prods = []
    for T_inj in (5000.0, 300.0):
        ds = _synthetic(cfg, 0, (), T_injected=T_inj)
        f = tmp_path / f"c_{T_inj:g}.nc"
        write_netcdf(ds, f, "float64")
        prod = tmp_path / f"p_{T_inj:g}.nc"
        write_netcdf(reduce_sigma(_cfg(**{"monte_carlo.chunk_size": R}), 0, [f]), prod, "float64")
        prods.append(xr.open_dataset(prod))
    a, b = prods
    for v in a.data_vars:
        if v.startswith("example_"):
            continue
        assert np.array_equal(a[v].values, b[v].values, equal_nan=a[v].dtype.kind == "f"), v


def test_pooled_and_residence_statistics(files):
    cfg, (p0, _), _ = files
    with xr.open_dataset(p0) as p:
        # sum over the bed cells of r 1e-7 (cells 2..9), divided by the bed space-time (NX - 2) t_end, mean over r
        expected = np.mean(np.arange(R) * 1e-7 * (10 - N_INJ)) / ((NX - N_INJ) * T_END)
        assert float(p.pooled_exceedance[0]) == pytest.approx(expected, rel=1e-12)
        assert float(p.pooled_exceedance[1]) == 0.0
        # (cell, realization) pairs with any time above, of all NX cells (bed material at t = 0): r >= 1 in cells 2..9
        assert float(p.fraction_any_above[0]) == pytest.approx((R - 1) / R * (10 - N_INJ) / NX)
        assert int(p.time_above_n[0]) == (R - 1) * (10 - N_INJ) and int(p.time_above_n[1]) == 0
        assert float(p.time_above_quantile.sel(quantile=0.5)[0]) == pytest.approx(np.median(np.arange(1, R)) * 1e-7)
        cdf = p.time_above_cdf.values[0]
        assert cdf[0] == pytest.approx(0.0, abs=1e-12) and cdf[-1] == pytest.approx(1.0, abs=1e-3)
        assert np.isnan(p.time_above_cdf.values[1]).all()  # no samples: NaN, not a made-up density
        # the product aggregates the runs' own flags (one rule, netcdf.diagnostic_variables), not E_hs_max again
        assert int(p.energy_budget_exceeded) == 1
        assert float(p.energy_budget_exceeded_fraction) == pytest.approx(1 / R)


def test_summary_stacks_sigma(files):
    cfg, prods, tmp = files
    out = tmp / "summary.nc"
    write_netcdf(summarize(cfg, prods[::-1]), out, "float64")
    with xr.open_dataset(out) as s:
        np.testing.assert_allclose(s.sigma.values, [0.03, 0.05])
        assert s.probe_exceedance.dims == ("sigma", "T_ig")
        np.testing.assert_allclose(s.CV_s.values, [0.03 / 0.8, 0.05 / 0.8])
        np.testing.assert_allclose(s.CV_g.values, [0.03 / 0.2, 0.05 / 0.2])
        assert list(s.n_failed.values) == [0, 1]
        for v in s.variables.values():
            assert "units" in v.attrs


def test_reduce_rejects_incomplete_sets(files, capsys):
    """The library raises BadInput; the CLI reports it in one line with exit code 2 and writes nothing."""
    from pipeline.cli import main
    from pipeline.errors import BadInput

    cfg, _, tmp = files
    with pytest.raises(BadInput, match="expected 0..39"):  # realizations 25..39 missing
        reduce_sigma(cfg, 0, [tmp / "s0_c0.nc"])
    cfg_path = tmp / "cfg.yaml"
    cfg_path.write_text(cfg.to_yaml())
    assert main(["reduce", str(cfg_path), "--sigma-index", "0", "-o", str(tmp / "bad.nc"), str(tmp / "s0_c0.nc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: chunk files hold") and "expected 0..39" in err[-1]
    assert not (tmp / "bad.nc").exists()


# ------------------------------------------------------------------------------------------------
# Streamed reduction (design.md 2, pipeline/products/ensemble.py): the frames are read a block of realizations
# at a time, one chunk file at a time; the products must not depend on the blocks, the files or their order,
# and the frame sums must be the whole-array sums in realization order, bit for bit.
# ------------------------------------------------------------------------------------------------


def _random_frames(cfg, failed=(5, 22)):
    """The synthetic set with random float64 frames (written as float64, so that the order of a sum shows in its
    last bits: float32 values of similar size add up exactly in float64 in any order)."""
    ds = _synthetic(cfg, 0, failed)
    rng = np.random.default_rng(7)
    shape = (R, NX, NT)
    ds["T_ps"] = ds.T_ps + rng.uniform(0.0, 500.0, shape)
    ds["rate"] = ds.rate * rng.lognormal(0.0, 3.0, shape)
    ds["alpha_s"] = ds.alpha_s + rng.uniform(-0.05, 0.05, shape)
    for v in ("T_ps", "rate", "alpha_s"):
        ds[v].attrs["units"] = {"T_ps": "K", "rate": "s-1", "alpha_s": "1"}[v]
    return ds


def _write_split(ds, tmp_path, name, edges):
    files = []
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        f = tmp_path / f"{name}_{k}.nc"
        write_netcdf(ds.isel(realization=slice(a, b)), f, "float64")
        files.append(f)
    return files


def _same_products(a, b):
    assert set(a.variables) == set(b.variables)
    for v in a.variables:
        assert a[v].dtype == b[v].dtype and np.array_equal(a[v].values, b[v].values, equal_nan=a[v].dtype.kind == "f"), v


def test_streamed_products_do_not_depend_on_blocks_or_files(tmp_path, monkeypatch):
    """One file or three uneven ones given in shuffled order, blocks of 3 realizations or of all: the same
    bits in every product (two failed realizations make the blocks skip indices)."""
    import pipeline.products.ensemble as ensemble

    cfg = _cfg(**{"monte_carlo.chunk_size": 20})
    ds = _random_frames(cfg)
    one = _write_split(ds, tmp_path, "one", [0, R])
    three = _write_split(ds, tmp_path, "three", [0, 7, 27, R])
    prods = {}
    for name, files, block in (("one", one, R), ("three", three[::-1], 3), ("three_big", [three[1], three[0], three[2]], R)):
        monkeypatch.setattr(ensemble, "BLOCK_REALIZATIONS", block)
        out = tmp_path / f"p_{name}.nc"
        write_netcdf(reduce_sigma(cfg, 0, files), out, "float64")
        prods[name] = xr.load_dataset(out)
    _same_products(prods["one"], prods["three"])
    _same_products(prods["one"], prods["three_big"])
    assert int(prods["one"].n_failed) == 2


def test_streamed_frame_sums_equal_the_whole_array_sums(tmp_path, monkeypatch):
    """The maps equal an independent whole-array NumPy reduction in realization order (what the reduction
    computed before it streamed), bit for bit, while blocks of 3 realizations are read; and the data are
    such that another summation order (partial sums per block) would change the bits."""
    import pipeline.products.ensemble as ensemble
    from pipeline.products.reduce import open_chunks, reduce_dataset

    cfg = _cfg(**{"monte_carlo.chunk_size": 20})
    ds = _random_frames(cfg)
    files = _write_split(ds, tmp_path, "c", [0, 20, R])
    monkeypatch.setattr(ensemble, "BLOCK_REALIZATIONS", 3)
    with xr.open_dataset(files[0]) as f0, xr.open_dataset(files[1]) as f1:
        whole = xr.concat([f0.load(), f1.load()], "realization")
    ok = whole.status.values == 0
    T = whole.T_ps.values[ok].astype(np.float64)  # (realization, x, t), realization order
    rate = whole.rate.values[ok].astype(np.float64)
    alpha = whole.alpha_s.values[ok].astype(np.float64)
    bed = whole.inflow_fraction.values[ok].astype(np.float64) < 0.5
    n_bed = bed.sum(axis=0)
    T_sum = np.where(bed, T, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ref = {"mean_T_ps": np.where(n_bed > 0, T_sum / n_bed, np.nan),
               "mean_rate": np.where(n_bed > 0, np.where(bed, rate, 0.0).sum(axis=0) / n_bed, np.nan),
               "mean_alpha_s": alpha.mean(axis=0), "n_bed": n_bed}
    for name, files_given in (("files", files), ("dataset", None)):  # both ways of reading the frames
        out = reduce_dataset(cfg, open_chunks(files), 0, files_given)
        for v, expected in ref.items():
            assert np.array_equal(out[v].values, expected, equal_nan=True), (name, v)
        np.testing.assert_array_equal(out.probe_samples.values.size, ok.sum())
    # the test can fail: partial sums per block of 3 give other bits for these data
    blocked = sum(np.where(bed, T, 0.0)[i:i + 3].sum(axis=0) for i in range(0, T.shape[0], 3))
    assert not np.array_equal(blocked, T_sum)


def test_frame_pass_memory_does_not_grow_with_realizations(monkeypatch):
    """The pass over the frames holds a few blocks, not the ensemble: NumPy's allocations traced while 1000
    realizations stream in blocks of 8 peak far below one field of the whole ensemble (a block kept alive,
    e.g. through a view of the probe frame, would reach several)."""
    import tracemalloc

    from pipeline.products.ensemble import dataset_blocks, frame_statistics

    n, nx, nt = 1000, 20, 50
    rng = np.random.default_rng(1)
    ds = xr.Dataset({v: (("realization", "x", "t"), rng.uniform(0.1, 0.9, (n, nx, nt)).astype(np.float32))
                     for v in ("alpha_s", "T_ps", "rate", "inflow_fraction")})
    one_field = n * nx * nt * 8
    tracemalloc.start()
    try:
        fs = frame_statistics(dataset_blocks(ds, np.arange(n), block=8), [0.5, 0.7], 10, nx, nt)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert fs.n == n and fs.T_ps_h.shape == (n, nx)
    assert peak < 0.25 * one_field, (peak, one_field)


@pytest.mark.parametrize("front_window, half, hot_seen", [(0.0, 0, False), (1.6e-4, 2, False), (3.0e-4, 3, True)])
def test_front_window_is_a_length_of_bed(tmp_path, front_window, half, hot_seen):
    """The front-following probe takes the peak T_ps within analysis.probe.front_window (m, rounded to whole
    cells: dx = 1e-4 m here) of each realization's own front.  A 900 K cell three cells behind the front at
    t_h (cell 4; front cell 7) is inside a 0.3 mm window and outside 0 and 0.16 mm."""
    cfg = _cfg(**{"analysis.probe.front_window": front_window})
    ds = _synthetic(cfg, 0)
    ds["T_ps"][:, 4, 5] = 900.0
    f = tmp_path / "c.nc"
    write_netcdf(ds, f, "float64")
    prod = tmp_path / "p.nc"
    write_netcdf(reduce_sigma(cfg, 0, [f]), prod, "float64")
    with xr.open_dataset(prod) as p:
        expected = [1.0, 1.0] if hot_seen else [9 / 40, 4 / 40]
        np.testing.assert_allclose(p.front_exceedance.values, expected)
        assert f"+-{half} cells" in p.front_samples.attrs["long_name"]
        np.testing.assert_allclose(p.front_samples.values, 900.0 if hot_seen else 300.0 + 10.0 * np.arange(R))
