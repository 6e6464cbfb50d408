"""Per-sigma products (``hotspots reduce``); the across-sigma summary is pipeline.products.summary.

Reductions read the chunk files of one sigma lazily (Dask-xarray, design.md 6, under the synchronous
scheduler because HDF5 is not thread-safe).  The saved frames, the only inputs that grow with realizations
times the grid, are read a block of realizations at a time (pipeline.products.ensemble), so the memory does not grow
with the ensemble; the per-realization accumulators and diagnostics are gathered whole.  The shared product
blocks are in pipeline.products.blocks, the front and bed rules in pipeline.products.front.  Estimators are those of
physics.md 6.4 and 11:

- ensemble means <T_ps>_s(x, t), <Rdot>_s(x, t) and the exceedance fraction P[T_ps > T_ig](x, t) with
  Wilson 95 % intervals, over the realizations that did not fail;
- the probe (x_h, t_h): t_h = analysis.probe.t (the saved frame at or just below it), x_h on the
  ensemble-mean front at t_h (``x: auto``) or the configured x; at the probe the empirical exceedance with
  its Wilson interval, the KDE PDF and CDF of T_ps (Gaussian kernel, MATLAB ksdensity bandwidth
  h = MAD/0.6745 (4/(3N))^(1/5), see pipeline.products.stats), the same at +-2 cells, and the front-following probe
  (each realization's peak T_ps within analysis.probe.front_window, in whole cells, of its own front at t_h);
- pooled space-time exceedance (time-weighted: sum of dt with T_ps > T_ig over every step, from the exact
  accumulators), residence time (total and longest contiguous time above) as reflected KDEs, and the
  share of (cell, realization) pairs with any time above;
- space-time means of T_ps and of the rate from the exact per-step integrals (solver accumulators
  T_ps_time_integral, rate_time_integral, bed_time), not from the saved frames;
- bed material only: every statistic counts only cells that hold bed material, inflow_fraction < 0.5
  (solver/state.py BED_FRACTION; the material injected through the piston face is not bed).  Per step in
  the solver's accumulators, per saved frame in the frame statistics (maps, probes, front);
- every ensemble mean over realizations carries its percentile-bootstrap interval, the share of the
  largest realization (``_max_share``), a Hill tail index (``_tail_index``, top 10 %) and
  ``_interval_reliable`` (0 where the tail index is below stats.TAIL_INDEX_RELIABLE = 2 or cannot be
  estimated: there the bootstrap's measured coverage is far below 95 %), and the median, 90 % and 99 %
  quantiles of the per-realization values (``_quantile``);
- failures: failed realizations are excluded and counted; above monte_carlo.max_failed_fraction the
  reduction fails (exit code 3).
"""
from __future__ import annotations

from contextlib import contextmanager

import dask
import netCDF4
import numpy as np
import xarray as xr

from solver.state import BED_FRACTION

from . import stats
from .ensemble import FRAME_FIELDS, dataset_blocks, file_blocks, file_realizations, frame_statistics, in_realization_order
from ..errors import BadInput, check_failed_fraction
from .front import ensemble_front_level, front_peak, front_position, window_half_cells
from ..run.netcdf import global_attrs
from ..run.parameters import energy_budget, probe_frame
from .blocks import (BED, FRAME_NOTE, MATERIAL_SUFFIX, QUANTILES, event_block, event_distribution_block, kde_block,
                     mean_interval, pooled_exceedance, rate_integral, residence_block)

PROBE_OFFSETS = np.arange(-2, 3)
REQUIRED_FIELDS = FRAME_FIELDS
REQUIRED_VARS = ("status", "time_above", "longest_above", "T_ps_max", "E_hs_max", "energy_budget_exceeded",
                 "alpha_s_initial", "rejections",
                 "sigma", "T_ps_time_integral", "rate_time_integral", "bed_time")
#: the variables the chunk files hold when the config asks for them (pipeline/run/netcdf.py writes them)
SHELL_VARS = ("runaway", "runaway_time", "runaway_depth", "shell_audit_residual")
MATERIAL_VARS = ("material_time_above", "material_T_ps_max", "material_rate_time_integral")
#: HDF5 chunk cache per variable of the chunk files a reduction opens: none.  netCDF's default (64 MiB per
#: variable, kept while the file is open) grew the reduction by about 80 MB per paper chunk file, and even
#: 1 MiB kept about 3 MB per file; a reduction reads every disk chunk (one realization of one variable) whole
#: and once, so a cache saves nothing.
READ_CHUNK_CACHE_BYTES = 0


@contextmanager
def small_chunk_cache():
    """Files opened inside get ``READ_CHUNK_CACHE_BYTES`` of HDF5 chunk cache per variable."""
    size, nelems, preemption = netCDF4.get_chunk_cache()
    netCDF4.set_chunk_cache(READ_CHUNK_CACHE_BYTES, nelems, preemption)
    try:
        yield
    finally:
        netCDF4.set_chunk_cache(size, nelems, preemption)


def open_chunks(files) -> xr.Dataset:
    """Open the chunk files of one sigma as one lazy (Dask) dataset along ``realization``, sorted by it.

    One Dask chunk per file (Dask chunks of single realizations, the files' chunking on disk, made the
    reduction twice as slow through task overhead alone).  The files are concatenated in the order of their
    first realization, so that the dataset is already sorted in the usual case (files of consecutive
    realizations) and sorting does not reorder Dask chunks.
    """
    paths = [path for path, _ in file_realizations(files)]
    ds = xr.open_mfdataset(paths, combine="nested", concat_dim="realization", data_vars="minimal",
                           coords="minimal", compat="override", engine="netcdf4", parallel=False,
                           chunks={"realization": -1})
    r = ds["realization"].values
    if r.size > 1 and not (np.diff(r) > 0).all():
        ds = ds.sortby("realization")
    return ds


def _gather(ds, name, index, dims):
    """A per-realization variable of the realizations at positions ``index``, whole, in float64 if float."""
    with dask.config.set(scheduler="synchronous"):
        v = ds[name].isel(realization=index).transpose(*dims).values
    return v.astype(np.float64) if v.dtype.kind == "f" else v


def _check_inputs(cfg, ds, sigma_index):
    """BadInput unless ``ds`` holds the chunk files of sigma[sigma_index] of this config; the status."""
    missing = [f for f in REQUIRED_FIELDS if f not in ds]
    if missing:
        raise BadInput(f"output.fields: the products need {', '.join(REQUIRED_FIELDS)}; "
                             f"the chunk files lack {', '.join(missing)}")
    missing = [v for v in REQUIRED_VARS if v not in ds.variables]
    if missing:
        raise BadInput(f"these are not hotspots chunk files: {', '.join(missing)} missing")
    for key, wanted, names in (("hotspot.model", cfg.hotspot.model == "shell", SHELL_VARS),
                               ("analysis.material_frame", cfg.analysis.material_frame, MATERIAL_VARS)):
        missing = [v for v in names if v not in ds.variables]
        if wanted and missing:
            raise BadInput(f"{key}: the config asks for {', '.join(missing)}, which the chunk files lack; rerun the "
                           "chunks")
    sig = cfg.porosity.sigma[sigma_index]
    if not np.isclose(float(ds.sigma), sig):
        raise BadInput(f"chunk files hold sigma = {float(ds.sigma):g}, config sigma[{sigma_index}] = {sig:g}")
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    if not np.allclose(ds.T_ig.values, T_ig):
        raise BadInput("analysis.T_ig: chunk files were run with other thresholds; rerun the chunks")
    status = ds.status.values
    n_total = status.size
    expected = cfg.monte_carlo.realizations
    if n_total != expected or not np.array_equal(np.sort(ds.realization.values), np.arange(expected)):
        raise BadInput(f"chunk files hold {n_total} realizations, expected 0..{expected - 1} exactly once")
    return status


def _map_products(fs) -> dict:
    """The (x, t) maps and the exceedance field: means over the realizations holding bed material."""
    nb = fs.n_bed
    n_above = fs.n_above
    mean_alpha = fs.alpha_s_mean
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_T_map = np.where(nb > 0, fs.T_ps_sum / nb, np.nan)
        mean_rate_map = np.where(nb > 0, fs.rate_sum / nb, np.nan)
        exc_map = np.where(nb > 0, n_above / nb, np.nan)
    lo, hi = stats.wilson_interval(n_above, np.broadcast_to(nb, n_above.shape))
    lo, hi = np.where(nb > 0, lo, np.nan), np.where(nb > 0, hi, np.nan)
    frame_note = {"comment": f"bed material only ({BED}); " + FRAME_NOTE}
    return {
        "mean_T_ps": (("x", "t"), mean_T_map, {"units": "K", "long_name": "<T_ps>_s, ensemble mean of the pore-surface temperature", "cell_methods": "realization: mean", **frame_note}),
        "mean_rate": (("x", "t"), mean_rate_map, {"units": "s-1", "long_name": "<Rdot>_s, ensemble mean of the reaction rate", "cell_methods": "realization: mean", **frame_note}),
        "mean_alpha_s": (("x", "t"), mean_alpha, {"units": "1", "long_name": "<alpha_s>_s (all material)", "cell_methods": "realization: mean", "comment": FRAME_NOTE}),
        "mean_inflow_fraction": (("x", "t"), fs.inflow_fraction_mean, {"units": "1", "long_name": "ensemble mean of inflow_fraction (1: material injected through the piston face)", "cell_methods": "realization: mean", "comment": FRAME_NOTE}),
        "n_bed": (("x", "t"), nb, {"units": "1", "long_name": "number of realizations holding bed material at (x, t)"}),
        "exceedance": (("T_ig", "x", "t"), exc_map, {"units": "1", "long_name": "P[T_ps > T_ig](x, t), fraction of the realizations holding bed material", "ancillary_variables": "exceedance_lo exceedance_hi", **frame_note}),
        "exceedance_lo": (("T_ig", "x", "t"), lo, {"units": "1", "long_name": "Wilson 95 % interval of exceedance, lower"}),
        "exceedance_hi": (("T_ig", "x", "t"), hi, {"units": "1", "long_name": "Wilson 95 % interval of exceedance, upper"}),
    }


def _probe_products(cfg, fs, x, k_h, T_ig):
    """The probe (x_h, t_h) on the ensemble-mean front, its offsets and the front-following probe; returns
    (variables, i_h, x_front, compacted alpha_s)."""
    nx = x.size
    n_ok = fs.n
    data = {}
    mean_alpha = fs.alpha_s_mean
    # the ensemble-mean front, searched in the bed
    start, a_comp, level = ensemble_front_level(mean_alpha[:, k_h], fs.inflow_fraction_mean[:, k_h],
                                                cfg.porosity.mean)
    x_front = front_position(mean_alpha[:, k_h], x, level, start)
    if cfg.analysis.probe.x == "auto":
        if not np.isfinite(x_front):
            raise BadInput("analysis.probe: no compaction front in the ensemble mean at t_h; choose probe.x")
        i_h = int(np.argmin(np.abs(x - x_front)))  # the cell centre nearest to the mean front
    else:
        i_h = int(np.argmin(np.abs(x - float(cfg.analysis.probe.x))))
    T_h, a_h, f_h = fs.T_ps_h, fs.alpha_s_h, fs.inflow_fraction_h  # (realization, x) at t_h
    T_h = np.where(f_h < BED_FRACTION, T_h, np.nan)  # injected material is no sample
    data.update(kde_block(T_h[:, i_h], "probe", T_ig))
    data["probe_samples"] = (("realization_ok",), T_h[:, i_h], {"units": "K", "long_name": "T_ps(x_h, t_h) per realization that did not fail (NaN: no bed material there)"})
    off = np.clip(i_h + PROBE_OFFSETS, 0, nx - 1)
    k_off = np.array([[(T_h[:, i] > T).sum() for T in T_ig] for i in off])
    n_off = np.array([np.isfinite(T_h[:, i]).sum() for i in off])[:, None] * np.ones((1, len(T_ig)), dtype=np.int64)
    lo_o, hi_o = stats.wilson_interval(k_off, n_off)
    with np.errstate(invalid="ignore", divide="ignore"):
        data["probe_offset_exceedance"] = (("offset", "T_ig"), np.where(n_off > 0, k_off / np.maximum(n_off, 1), np.nan), {"units": "1", "long_name": "fraction above T_ig at x_h + offset cells (bed material only)", "ancillary_variables": "probe_offset_exceedance_lo probe_offset_exceedance_hi", "comment": FRAME_NOTE})
    data["probe_offset_exceedance_lo"] = (("offset", "T_ig"), lo_o, {"units": "1", "long_name": "Wilson 95 % interval of probe_offset_exceedance, lower"})
    data["probe_offset_exceedance_hi"] = (("offset", "T_ig"), hi_o, {"units": "1", "long_name": "Wilson 95 % interval of probe_offset_exceedance, upper"})
    if cfg.analysis.probe.follow_front:
        half = window_half_cells(cfg.analysis.probe.front_window, cfg.dx)
        probes = [front_peak(a_h[r], T_h[r], f_h[r], level, half) for r in range(n_ok)]
        own = np.array([c for c, _ in probes], dtype=np.int64)
        peak = np.array([p for _, p in probes], dtype=np.float64)
        data.update(kde_block(peak, "front", T_ig))
        data["front_samples"] = (("realization_ok",), peak, {"units": "K", "long_name": f"peak T_ps within +-{half} cells (analysis.probe.front_window = {cfg.analysis.probe.front_window:g} m) of each realization's own front at t_h (bed material only)"})
        data["front_cell"] = (("realization_ok",), own, {"units": "1", "long_name": "each realization's front cell at t_h (-1: none)"})
    return data, i_h, x_front, a_comp


def _accumulator_products(cfg, ds, ok_idx, T_ig) -> dict:
    """Pooled, residence-time and space-time products from the exact per-step accumulators of the
    realizations at positions ``ok_idx``, gathered whole (pooled KDEs, quantiles, bootstraps), and the
    energy-budget diagnostic."""
    ta_v = _gather(ds, "time_above", ok_idx, ("realization", "x", "T_ig"))
    la_v = _gather(ds, "longest_above", ok_idx, ("realization", "x", "T_ig"))
    tmax = _gather(ds, "T_ps_max", ok_idx, ("realization", "x"))
    ehs = _gather(ds, "E_hs_max", ok_idx, ("realization",))
    # each realization's flag as the run wrote it (netcdf.diagnostic_variables owns the rule: u_p^2/2 for the
    # configuration source, the energy audit for the dissipation route)
    budget_flag = _gather(ds, "energy_budget_exceeded", ok_idx, ("realization",))
    tint = _gather(ds, "T_ps_time_integral", ok_idx, ("realization", "x"))
    rint = _gather(ds, "rate_time_integral", ok_idx, ("realization", "x"))
    bt = _gather(ds, "bed_time", ok_idx, ("realization", "x"))  # time each cell held bed material
    n_ok = ok_idx.size
    data = {}
    # pooled, time-weighted space-time statistics from the exact per-step accumulators, over the bed: every
    # accumulator counts a step only where the cell holds bed material at its end (solver hotspot_step)
    bed_total = bt.sum(axis=1)  # (realization,): bed space-time, s (per cell width)
    step_note = f"exact per-step integral (every time step, the step's end value), {BED}"
    data.update(mean_interval(pooled_exceedance(ta_v, bt), "pooled_exceedance", "1",
                               "pooled space-time fraction of bed material with T_ps > T_ig (time-weighted, every step)",
                               "per realization sum_x time_above / sum_x bed_time; " + step_note))
    data.update(mean_interval((ta_v > 0).mean(axis=1), "fraction_any_above", "1",
                               "fraction of (cell, realization) pairs with any time above T_ig",
                               "per realization the fraction of the cells with time_above > 0; every cell holds bed material at t = 0; " + step_note))
    data.update(residence_block(ta_v, "time_above", T_ig))
    data.update(residence_block(la_v, "longest_above", T_ig))
    T_st = tint.sum(axis=1) / bed_total
    rate_st = rint.sum(axis=1) / bed_total
    data.update(mean_interval(T_st, "mean_T_ps_spacetime", "K", "space-time mean of T_ps over the bed",
                               "per realization sum_x int T_ps dt / sum_x bed_time (weights dt dx over bed material), "
                               "then the mean over realizations; " + step_note))
    data.update(mean_interval(rate_st, "mean_rate_spacetime", "s-1", "space-time mean of the reaction rate over the bed",
                               "per realization sum_x int Rdot dt / sum_x bed_time (weights dt dx over bed material), "
                               "then the mean over realizations; " + step_note))
    data.update(mean_interval(rate_integral(rint, cfg.dx, axis=1), "rate_integral", "m",
                               "integral of the reaction rate over time and over the bed length",
                               "per realization sum_x dx int Rdot dt over bed material: the reaction progress "
                               "(expected Arrhenius events per reacting unit, no depletion) integrated along x; " + step_note))
    data.update(mean_interval(np.nanmax(tmax, axis=1), "peak_T_ps", "K",
                               "peak T_ps of a realization (maximum over bed cells and every step)", step_note))
    data["rate_time_integral"] = (("x",), rint.mean(axis=0), {"units": "1", "long_name": "ensemble mean of the time integral of the rate in each cell",
                                                                       "cell_methods": "time: sum realization: mean",
                                                                       "comment": "int Rdot dt over the time the cell held bed material: the reaction progress "
                                                                                  "(expected Arrhenius events per reacting unit) without depletion; " + step_note})
    data["bed_time_mean"] = (("x",), bt.mean(axis=0), {"units": "s", "long_name": "ensemble mean of the time each cell held bed material",
                                                       "cell_methods": "time: sum realization: mean"})
    data["T_ps_max_mean"] = (("x",), tmax.mean(axis=0), {"units": "K", "long_name": "ensemble mean of the per-step maximum of T_ps",
                                                                "cell_methods": "time: maximum realization: mean", "comment": step_note})
    budget = energy_budget(cfg)
    exceeded = budget_flag > 0
    data["energy_budget"] = ((), budget, {"units": "J kg-1", "long_name": "internal energy the shock delivers, u_p^2/2"})
    data["E_hs_max"] = ((), float(ehs.max()) if n_ok else np.nan, {"units": "J kg-1", "long_name": "largest hot-spot heat per unit solid mass (bed material)"})
    data["energy_budget_exceeded"] = ((), np.int8(exceeded.any()), {"units": "1", "long_name": "1 if energy_budget_exceeded is set in any realization (the hot spots hold more heat than the flow supplies)",
                                                                     "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "within_budget budget_exceeded",
                                                                     "comment": "configuration source: E_hs_max > energy_budget (u_p^2/2; always 0 without a piston); dissipation route: the reservoir exceeded the audit's dissipated energy (docs/energy.md)"})
    data["energy_budget_exceeded_fraction"] = ((), exceeded.mean() if n_ok else np.nan, {"units": "1", "long_name": "fraction of realizations whose energy_budget_exceeded is set"})
    return data


def _material_products(cfg, ds, ok_idx, T_ig) -> dict:
    """The residence products of the material-frame accumulators (analysis.material_frame, physics.md 6.8): the
    estimators of the Eulerian ones (:func:`_accumulator_products`) on the values carried with the solid, named
    ``<eulerian name>_material``."""
    ta = _gather(ds, "material_time_above", ok_idx, ("realization", "x", "T_ig"))
    tmax = _gather(ds, "material_T_ps_max", ok_idx, ("realization", "x"))
    rint = _gather(ds, "material_rate_time_integral", ok_idx, ("realization", "x"))
    steps = _gather(ds, "steps", ok_idx, ("realization",)).astype(float)
    # the accumulators resolve time in steps: a carried value below one (mean) step of its realization is the
    # transport's mixing of a little hot solid into a cell, not a cell whose solid was above (physics.md 6.8)
    floor = cfg.time.t_end / np.maximum(steps, 1.0)
    resolved = np.where(ta >= floor[:, None, None], ta, 0.0)
    m = MATERIAL_SUFFIX
    note = ("material frame: the accumulator carried with the solid mass, at t_end the solid-mass average over each "
            f"cell of what its solid accumulated along its path; sources counted in {BED} (physics.md 6.8)")
    rule = ("a cell counts as above where its carried time above is at least one mean time step t_end/steps of its "
            "realization (the resolution of the accumulators; smaller values are the transport's mixing of a little "
            "hot solid into the cell)")
    data = {}
    data.update(mean_interval((resolved > 0).mean(axis=1), "fraction_any_above" + m, "1",
                              "fraction of the cells whose solid spent at least one time step above T_ig along its path",
                              "per realization the fraction of the cells with material_time_above >= t_end/steps; "
                              + rule + "; " + note))
    data.update(residence_block(resolved, "time_above" + m, T_ig))
    for k in ("grid", "pdf", "cdf", "quantile", "n"):
        data[f"time_above{m}_{k}"][2]["comment"] = rule
    data.update(mean_interval(rate_integral(rint, cfg.dx, axis=1), "rate_integral" + m, "m",
                              "integral along x of the time integral of the reaction rate along the solid's path",
                              "per realization sum_x dx material_rate_time_integral; " + note))
    data.update(mean_interval(np.nanmax(tmax, axis=1), "peak_T_ps" + m, "K",
                              "peak T_ps a realization's solid has seen (maximum over cells of material_T_ps_max)",
                              note))
    data["rate_time_integral" + m] = (("x",), rint.mean(axis=0), {
        "units": "1", "long_name": "ensemble mean of the time integral of the rate along the path of each cell's solid",
        "cell_methods": "time: sum realization: mean", "comment": note})
    data["T_ps_max_mean" + m] = (("x",), tmax.mean(axis=0), {
        "units": "K", "long_name": "ensemble mean of the peak T_ps each cell's solid has seen",
        "cell_methods": "time: maximum realization: mean", "comment": note})
    return data


def _runaway_products(cfg, ds, ok_idx) -> dict:
    """P_runaway with its Wilson interval and the distributions of the runaway time and depth over the realizations
    that did not fail and ran away (hotspot.model shell; docs/hotspot_shell.md 4, physics.md 6.8)."""
    flag = _gather(ds, "runaway", ok_idx, ("realization",))
    time = _gather(ds, "runaway_time", ok_idx, ("realization",))
    depth = _gather(ds, "runaway_depth", ok_idx, ("realization",))
    ran = flag == 1
    time, depth = np.where(ran, time, np.nan), np.where(ran, depth, np.nan)
    data = event_block(flag, "runaway", "a pore shell ran away (thermal runaway) before t_end")
    data.update(event_distribution_block(time, "runaway_time", "s", "runaway time"))
    data.update(event_distribution_block(depth, "runaway_depth", "m", "runaway depth below the first bed face"))
    data["runaway_time_samples"] = (("realization_ok",), time, {"units": "s", "long_name": "runaway time per realization that did not fail (NaN: no runaway)"})
    data["runaway_depth_samples"] = (("realization_ok",), depth, {"units": "m", "long_name": "runaway depth per realization that did not fail (NaN: no runaway)"})
    residual = _gather(ds, "shell_audit_residual", ok_idx, ("realization",))
    data["shell_audit_residual_max"] = ((), float(np.max(np.abs(residual))) if residual.size else np.nan, {
        "units": "1", "long_name": "largest |shell_audit_residual| over the realizations that did not fail",
        "comment": "relative residual of each run's shell heat balance (input + reaction - outflow = content)"})
    return data


def reduce_dataset(cfg, ds: xr.Dataset, sigma_index: int, files=None) -> xr.Dataset:
    """All per-sigma products from a (lazy) chunk dataset of one sigma (:func:`open_chunks`).

    ``files``: the chunk files ``ds`` was opened from; the frames are then read from them one file at a time
    (bounded memory) when they hold the realizations in order, else from ``ds``.  The products are the same
    bits either way.
    """
    status = _check_inputs(cfg, ds, sigma_index)
    sig = cfg.porosity.sigma[sigma_index]
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    n_total = status.size
    ok_idx = np.where(status == 0)[0]
    n_ok = ok_idx.size
    n_failed = n_total - n_ok
    # probe time: the saved frame at or just below analysis.probe.t
    t = ds.t.values
    x = ds.x.values
    nx = x.size
    k_h = probe_frame(cfg, t)
    # the frames, a block of realizations at a time: the maps are means over the realizations that hold bed
    # material at (x, t); the realizations left are finite by their status (the solver's guards)
    ok_real = ds.realization.values[ok_idx]
    file_reals = file_realizations(files) if files is not None else None
    if file_reals is not None and in_realization_order(file_reals):
        blocks = file_blocks(file_reals, ok_real)
    else:
        blocks = dataset_blocks(ds, ok_idx)
    fs = frame_statistics(blocks, T_ig, k_h, nx, t.size)
    data = _map_products(fs)
    probe, i_h, x_front, a_comp = _probe_products(cfg, fs, x, k_h, T_ig)
    data.update(probe)
    data.update(_accumulator_products(cfg, ds, ok_idx, T_ig))
    if cfg.analysis.material_frame:
        data.update(_material_products(cfg, ds, ok_idx, T_ig))
    if cfg.hotspot.model == "shell":
        data.update(_runaway_products(cfg, ds, ok_idx))
    a0 = _gather(ds, "alpha_s_initial", ok_idx, ("realization", "x"))
    # counts and the heterogeneity measures
    data["n_realizations"] = ((), n_total, {"units": "1", "long_name": "realizations run"})
    data["n_failed"] = ((), n_failed, {"units": "1", "long_name": "realizations excluded because they failed"})
    data["failed_realizations"] = (("failed",), ds.realization.values[status != 0], {"units": "1", "long_name": "indices of failed realizations"})
    data["failed_status"] = (("failed",), status[status != 0], {"units": "1", "long_name": "status codes of failed realizations"})
    data["rejections"] = ((), int(ds.rejections.sum()), {"units": "1", "long_name": "resampled out-of-bounds porosity draws"})
    data["initial_alpha_s_std"] = ((), float(a0.std()), {"units": "1", "long_name": "sample standard deviation of alpha_s(x, 0)"})
    data["CV_s"] = ((), sig / cfg.porosity.mean, {"units": "1", "long_name": "sigma / mean(alpha_s) (the paper's figure axis)"})
    data["CV_g"] = ((), sig / (1 - cfg.porosity.mean), {"units": "1", "long_name": "sigma / mean(alpha_g)"})
    data["x_h"] = ((), x[i_h], {"units": "m", "long_name": "probe position"})
    data["x_front_mean"] = ((), x_front, {"units": "m", "long_name": "ensemble-mean front position at t_h (interpolated)"})
    data["t_h"] = ((), t[k_h], {"units": "s", "long_name": "probe time (saved frame at or below analysis.probe.t)"})
    data["alpha_s_compacted"] = ((), a_comp, {"units": "1", "long_name": "compacted alpha_s (max of <alpha_s> at t_h)"})
    if fs.example is not None:
        data["example_alpha_s"] = (("x", "t"), fs.example["alpha_s"], {"units": "1", "long_name": "alpha_s of the first realization that did not fail"})
        data["example_T_ps"] = (("x", "t"), fs.example["T_ps"], {"units": "K", "long_name": "T_ps of the first realization that did not fail"})
        data["example_inflow_fraction"] = (("x", "t"), fs.example["inflow_fraction"], {"units": "1", "long_name": "inflow_fraction of the first realization that did not fail"})
    coords = {"x": ("x", x, {"units": "m", "long_name": "cell centre"}),
              "t": ("t", t, {"units": "s", "long_name": "time"}),
              "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold temperature"}),
              "offset": ("offset", PROBE_OFFSETS, {"units": "1", "long_name": "cells from x_h"}),
              "quantile": ("quantile", QUANTILES, {"units": "1", "long_name": "quantile level"}),
              "sigma": ((), sig, {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
              "sigma_index": ((), sigma_index, {"units": "1", "long_name": "index of sigma in porosity.sigma"}),
              "realization_ok": ("realization_ok", ds.realization.values[ok_idx],
                                 {"units": "1", "long_name": "realization index (within its sigma) of each realization that did not fail"})}
    out = xr.Dataset(data, coords=coords, attrs=global_attrs(cfg, f"hotspots products, sigma = {sig:g}"))
    out = out.set_coords([v for v in ("time_above_grid", "longest_above_grid", "time_above" + MATERIAL_SUFFIX + "_grid",
                                      "runaway_time_grid", "runaway_depth_grid") if v in out])
    out.attrs.update({
        "pooled_statistics": f"time-weighted over every time step (exact per-step accumulators); {BED}",
        "bed_material": f"every statistic counts only bed material: {BED}; frame statistics per saved frame, "
                        "accumulators per time step",
        "frames": FRAME_NOTE,
        "interval_method": "percentile bootstrap (1000 resamples) of the mean over realizations; <name>_interval_reliable = 0 "
                           f"where the Hill tail index (top {stats.HILL_FRACTION:.0%}) is below {stats.TAIL_INDEX_RELIABLE:g}",
        "kde_bandwidth_rule": "Gaussian kernel, h = MAD/0.6745 (4/(3N))^(1/5) (MATLAB ksdensity default); residence times reflected at 0",
        "probe_rule": "t_h: saved frame at or below analysis.probe.t; x_h (x: auto): the cell centre nearest to where <alpha_s>, "
                      "scanned from the piston, first falls below the midpoint of its initial value and its maximum at t_h",
        "excluded_realizations": f"{n_failed} failed realizations excluded of {n_total}",
    })
    return out


def reduce_sigma(cfg, sigma_index, files) -> xr.Dataset:
    """``hotspots reduce``: the products of the chunk files ``files`` of sigma[sigma_index].  Raises BadInput
    for files that cannot be opened or reduced, NumericalFailure above monte_carlo.max_failed_fraction of
    failed realizations (physics.md 6.7); the CLI writes the result."""
    with small_chunk_cache():
        try:
            ds = open_chunks(files)
        except (OSError, ValueError) as e:
            raise BadInput(f"cannot open the chunk files: {e}") from None
        check_failed_fraction(ds.status.values, cfg.monte_carlo.max_failed_fraction,
                              f"realizations failed at sigma index {sigma_index}")
        return reduce_dataset(cfg, ds, sigma_index, files)
