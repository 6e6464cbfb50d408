"""Multilevel Monte Carlo on the solver: coupled samples, level files, the rounds of the adaptive algorithm
and the product ``mlmc.nc`` (the estimators are in :mod:`pipeline.mlmc.estimators`).

**Levels.** Level l runs the study on ``mlmc.cells[l]`` cells (the grids double). A sample of level l >= 1 is
a coupled pair: ONE physical bed (porosity.field.grain_size; pipeline/run/fields.py), averaged onto grid l and
onto grid l-1 (:func:`coupled_fields`), both runs solved, and the per-realization quantities of both kept.
Level 0's samples are single runs on the coarsest grid. Levels never draw independent beds for the two
members of a pair; the samples of different levels are independent (their bed realization indices differ,
:func:`sample_realization`). Because the bed is a property of the material and each grid takes its exact
cell averages, the coarse member of level l's pairs has exactly the law of level l-1's samples, which the
telescoping sum needs (a per-cell field, whose law changes with the grid, is refused by the config).

**Quantities** (per realization, bed material only, as in the Monte Carlo products):

- ``peak_T_ps``: max over bed cells and every step of T_ps (the solver's per-step accumulator), K;
- ``front_probe``: the front-following probe, the peak T_ps within analysis.probe.front_window of the
  realization's own front at t_h (pipeline/products/front.py rules; the front level is the uniform mean bed's, as in
  the rare-event study, :func:`pipeline.rare.study.front_level`, on each level's own grid), K;
- ``mean_rate_spacetime``: sum_x int Rdot dt / sum_x bed_time (the space-time mean of the rate), s-1;
- ``mean_time_above``: the mean over the bed length of the total time with T_ps > T (per threshold), s;
- the exceedances P[g > T] of ``peak_T_ps`` and ``front_probe`` through the smoothed indicator of
  :mod:`pipeline.mlmc.estimators` (width delta_l = mlmc.smoothing.width 2^(-rate l)).

A sample whose run failed on either grid, or whose quantities are not finite (no front found), is counted
and left out of the statistics of its level; above monte_carlo.max_failed_fraction of samples with a failed
run in a level the product refuses (physics.md 6.7).

**Cost.** Every sample records its solver work, the sum over its runs of cells x time steps (the steps the
solver took, per lane), and every level file the CPU time of its runs (``time.process_time``). The
allocation uses the work in cell-steps: it is measured, not assumed, and it is the same number on every
rerun, so the allocation and therefore the product are bit-reproducible; the CPU seconds (which are not)
go to the product beside it, with the rates fitted from both.

**Rounds.** The adaptive algorithm (mlmc.next_targets) runs as ``mlmc.max_rounds`` rounds per sigma. Round
0 sets N0 samples on levels 0..start_levels-1; round k >= 1 reads the samples round k-1 asked for and sets
the next targets. Samples are numbered per level, 0, 1, ..., and a round only ever adds samples after the
last one, in files of at most ``mlmc.chunk_size`` samples cut at multiples of it
(``level_<l>/samples_<a>_<b>.nc``, samples a..b-1), so a file's content depends on (config, level, a, b)
alone, whatever the round, the job order or the machine. A round after the algorithm finished repeats its
predecessor. The product reads the samples the last round asked for; it is marked ``converged`` only if the
algorithm's stopping rule holds on exactly those samples.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import xarray as xr

from . import estimators as mlmc
from ..errors import check_failed_fraction
from ..run.netcdf import global_attrs

#: Tag of the multilevel samples' bed realization indices (sample_realization).
MLMC_TAG = 0x4D4C
#: Realizations per solver call within a level file (lanes are independent: the bits do not depend on it).
BATCH = 64
UNITS = {"peak_T_ps": "K", "front_probe": "K", "mean_rate_spacetime": "s-1", "mean_time_above": "s"}
LONG = {
    "peak_T_ps": "peak T_ps of a realization (maximum over bed cells and every step)",
    "front_probe": "peak T_ps within analysis.probe.front_window of the realization's own front at t_h",
    "mean_rate_spacetime": "space-time mean of the reaction rate over the bed (sum_x int Rdot dt / sum_x bed_time)",
    "mean_time_above": "mean over the bed length of the total time with T_ps > T_ig",
}
PER_THRESHOLD = ("mean_time_above",)


# --------------------------------------------------------------------------------------------------
# Levels, beds and runs
# --------------------------------------------------------------------------------------------------

def thresholds(cfg) -> np.ndarray:
    """The exceedance thresholds: mlmc.thresholds, or analysis.T_ig when null (K)."""
    m = cfg.mlmc
    return np.asarray(m.thresholds if m.thresholds is not None else cfg.analysis.T_ig, dtype=np.float64)


def seed(cfg) -> int:
    return int(cfg.mlmc.seed if cfg.mlmc.seed is not None else cfg.monte_carlo.seed)


def level_config(cfg, level: int):
    """The study on level ``level``'s grid: mlmc.cells[level] cells, the fields the quantities need
    (alpha_s, T_ps), frames at every half of t_h (the probe needs the frame at t_h; the other quantities
    come from the exact per-step accumulators) and the exceedance thresholds as analysis.T_ig (the
    accumulated time above)."""
    from ..config import config_from_dict

    d = cfg.to_dict()
    d["grid"]["cells"] = int(cfg.mlmc.cells[level])
    d["output"]["fields"] = ["alpha_s", "T_ps"]
    d["output"]["dtype"] = "float64"
    d["time"]["output_interval"] = 0.5 * float(cfg.analysis.probe.t)
    d["analysis"]["T_ig"] = thresholds(cfg).tolist()
    d.pop("mlmc", None)
    d["rare_event"] = None
    return config_from_dict(d)


def sample_realization(level: int, sample: int) -> int:
    """The bed realization index of sample ``sample`` of ``level``: MLMC_TAG 2^40 + level 2^32 + sample, far
    above the plain Monte Carlo realizations 0, 1, ... (which stay below 2^32), so the levels' beds are
    independent of each other and of the plain ones."""
    if not 0 <= sample < 2 ** 32 or not 0 <= level < 2 ** 8:
        raise ValueError(f"sample {sample} of level {level} is out of range")
    return (MLMC_TAG << 40) + (int(level) << 32) + int(sample)


def coupled_fields(cfg, sigma_index: int, level: int, samples) -> tuple[np.ndarray, np.ndarray | None]:
    """alpha_s of the samples of ``level`` on grid l (nx_l, n) and on grid l-1 (nx_{l-1}, n): the cell
    averages of ONE physical bed per sample (:func:`pipeline.run.fields.sample_field` on both grids from one
    draw; None at level 0)."""
    from ..run.fields import sample_field

    por, m = cfg.porosity, cfg.mlmc
    sigma = por.sigma[sigma_index]
    grids = (m.cells[level],) if level == 0 else (m.cells[level], m.cells[level - 1])
    pairs = [sample_field(por, seed(cfg), sigma, sample_realization(level, int(n)), grids, cfg.grid.length)
             for n in samples]
    fine = np.stack([p[0] for p in pairs], axis=1)
    return fine, (None if level == 0 else np.stack([p[1] for p in pairs], axis=1))


def plain_fields(cfg, sigma_index: int, realizations) -> np.ndarray:
    """alpha_s on the finest level's grid of the plain Monte Carlo realizations: the beds the study's own
    Monte Carlo chunks run (:func:`pipeline.run.simulate.sample_fields` on that grid)."""
    from ..run.simulate import sample_fields

    return sample_fields(level_config(cfg, len(cfg.mlmc.cells) - 1), sigma_index, realizations)[0]


def _sum_over_x(a: np.ndarray) -> np.ndarray:
    """Sums over the cell axis of a (..., x, lanes) accumulator, per lane: (lanes, ...). Each lane's cells
    are summed as one contiguous row, so the bits do not depend on how many lanes share the batch (numpy's
    summation order along a strided axis would)."""
    rows = np.ascontiguousarray(np.moveaxis(a, (-2, -1), (-1, 0)))  # (lanes, ..., x)
    return rows.sum(axis=-1)


def evaluate(lcfg, alpha: np.ndarray, threads: int = 1) -> dict:
    """The quantities of the fields ``alpha`` (nx, n) on the level config ``lcfg``: (n,) arrays, and
    ``mean_time_above`` (n, thresholds); ``status``, ``work`` (cells x steps) and ``cpu_time`` (s, total)."""
    from ..products.front import front_peak, window_half_cells
    from ..rare.study import front_level
    from ..run.parameters import probe_frame
    from ..run.simulate import run_batch

    nx, n = alpha.shape
    half = window_half_cells(lcfg.analysis.probe.front_window, lcfg.dx)
    level = front_level(lcfg)
    k_h = probe_frame(lcfg)
    K = len(lcfg.analysis.T_ig)
    res = {q: np.full(n, np.nan) for q in ("peak_T_ps", "front_probe", "mean_rate_spacetime")}
    res["mean_time_above"] = np.full((n, K), np.nan)
    res["status"] = np.zeros(n, dtype=np.int32)
    res["work"] = np.zeros(n, dtype=np.int64)
    cpu = 0.0
    for b0 in range(0, n, BATCH):
        sl = slice(b0, min(b0 + BATCH, n))
        m = sl.stop - sl.start
        t0 = _time.process_time()
        out = run_batch(lcfg, np.ascontiguousarray(alpha[:, sl]), threads)
        cpu += _time.process_time() - t0
        st = out["status"][:m]
        ok = st == 0
        a_h, T_h, f_h = (out["frames"][q, k_h, :, :m] for q in range(3))  # alpha_s, T_ps, inflow_fraction
        peak = np.full(m, np.nan)
        for r in np.flatnonzero(ok):
            peak[r] = front_peak(a_h[:, r], T_h[:, r], f_h[:, r], level, half)[1]
        bed_time = _sum_over_x(out["bed_time"][:, :m])
        with np.errstate(invalid="ignore", divide="ignore"):
            res["peak_T_ps"][sl] = np.where(ok, out["T_ps_max"][:, :m].max(axis=0), np.nan)
            res["mean_rate_spacetime"][sl] = np.where(ok, _sum_over_x(out["rate_int"][:, :m]) / bed_time, np.nan)
            res["mean_time_above"][sl] = np.where(ok[:, None], _sum_over_x(out["time_above"][:, :, :m]) / nx, np.nan)
        res["front_probe"][sl] = peak
        res["status"][sl] = st
        res["work"][sl] = nx * np.asarray(out["steps"][:m], dtype=np.int64)
    res["cpu_time"] = cpu
    return res


# --------------------------------------------------------------------------------------------------
# Level files
# --------------------------------------------------------------------------------------------------

QUANTITY_VARS = ("peak_T_ps", "front_probe", "mean_rate_spacetime", "mean_time_above")


def level_dataset(cfg, sigma_index: int, level: int, start: int, count: int, threads: int = 1,
                  plain: bool = False) -> xr.Dataset:
    """Samples start..start+count-1 of ``level`` (coupled pairs; ``plain``: the plain Monte Carlo
    realizations start..start+count-1 on the finest grid, fine member only)."""
    if plain:
        level = len(cfg.mlmc.cells) - 1
    samples = np.arange(start, start + count)
    if plain:
        fine_alpha, coarse_alpha = plain_fields(cfg, sigma_index, samples), None
    else:
        fine_alpha, coarse_alpha = coupled_fields(cfg, sigma_index, level, samples)
    t0 = _time.perf_counter()
    fine = evaluate(level_config(cfg, level), fine_alpha, threads)
    coarse = None if coarse_alpha is None else evaluate(level_config(cfg, level - 1), coarse_alpha, threads)
    wall = _time.perf_counter() - t0
    T = thresholds(cfg)
    data = {}
    for member, res in (("fine", fine), ("coarse", coarse)):
        for q in QUANTITY_VARS:
            dims = ("sample", "T_ig") if q in PER_THRESHOLD else ("sample",)
            shape = (count, T.size) if q in PER_THRESHOLD else (count,)
            v = np.full(shape, np.nan) if res is None else res[q]
            data[f"{q}_{member}"] = (dims, v, {"units": UNITS[q], "long_name": f"{LONG[q]}, {member} grid"})
        data[f"status_{member}"] = (("sample",), np.zeros(count, np.int32) if res is None else res["status"],
                                    {"units": "1", "long_name": f"solver status on the {member} grid (0 ok)"})
        data[f"cpu_time_{member}"] = ((), 0.0 if res is None else res["cpu_time"],
                                      {"units": "s", "long_name": f"CPU time of the {member}-grid runs of this file"})
    work = fine["work"] + (0 if coarse is None else coarse["work"])
    data["work"] = (("sample",), work, {"units": "1", "long_name": "solver work of the sample: sum over its runs of "
                                                                    "cells x time steps"})
    coords = {
        "sample": ("sample", samples, {"units": "1", "long_name": "sample index within the level"
                                       if not plain else "plain Monte Carlo realization index"}),
        "T_ig": ("T_ig", T, {"units": "K", "long_name": "exceedance threshold"}),
        "sigma": ((), cfg.porosity.sigma[sigma_index], {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
        "sigma_index": ((), sigma_index, {"units": "1", "long_name": "index of sigma in porosity.sigma"}),
    }
    what = "plain Monte Carlo on the finest level" if plain else f"multilevel samples, level {level}"
    ds = xr.Dataset(data, coords=coords, attrs=global_attrs(cfg, f"hotspots {what}, sigma index {sigma_index}"))
    ds.attrs.update({"level": level, "plain": int(plain), "start": int(start), "count": int(count),
                     "cells_fine": int(cfg.mlmc.cells[level]),
                     "cells_coarse": int(cfg.mlmc.cells[level - 1]) if (level and not plain) else 0,
                     "wall_time_s": wall})
    return ds


def chunk_ranges(have: int, target: int, chunk: int) -> list[tuple[int, int]]:
    """[have, target) cut at the multiples of ``chunk``: the sample files a round adds to a level."""
    out = []
    a = int(have)
    while a < target:
        b = min((a // chunk + 1) * chunk, int(target))
        out.append((a, b))
        a = b
    return out


def level_file(directory: str, sigma_index: int, level: int, a: int, b: int) -> str:
    return f"{directory}/mlmc/sigma_{sigma_index}/level_{level}/samples_{a}_{b}.nc"


# --------------------------------------------------------------------------------------------------
# Outputs of the estimator: the columns built from a level file
# --------------------------------------------------------------------------------------------------

def output_spec(cfg) -> list[dict]:
    """The estimator's outputs, in column order: dicts with ``kind`` (mean | exceedance), ``quantity``,
    ``threshold`` (K, or None), ``eps`` (target RMSE) and ``name`` (the product variable)."""
    T = thresholds(cfg)
    out = []
    for q, eps in cfg.mlmc.quantities:
        for t in (T if q in PER_THRESHOLD else [None]):
            out.append({"kind": "mean", "quantity": q, "threshold": t, "eps": eps, "name": q})
    for q, eps in cfg.mlmc.exceedance:
        for t in T:
            out.append({"kind": "exceedance", "quantity": q, "threshold": t, "eps": eps, "name": f"exceedance_{q}"})
    return out


def level_columns(cfg, ds: xr.Dataset, level: int, plain: bool = False):
    """(fine (n, K), coarse (n, K) or None, work (n,), n_drawn) of a level's samples (one or more files
    concatenated along ``sample``), the valid samples only: both runs ok and every output finite.
    ``plain``: plain Monte Carlo samples (fine member only, the exceedances as the indicator itself)."""
    spec = output_spec(cfg)
    T = thresholds(cfg)
    cols = {"fine": [], "coarse": []}
    for member in ("fine", "coarse"):
        for s in spec:
            g = ds[f"{s['quantity']}_{member}"].values
            if s["kind"] == "mean":
                cols[member].append(g if s["threshold"] is None else g[:, int(np.flatnonzero(T == s["threshold"])[0])])
    fine = np.array(cols["fine"]).T.reshape(ds.sizes["sample"], -1)
    coarse = np.array(cols["coarse"]).T.reshape(ds.sizes["sample"], -1)
    exc = [s for s in spec if s["kind"] == "exceedance"]
    if exc:
        m = cfg.mlmc
        ef, ec = [], []
        for q in dict.fromkeys(s["quantity"] for s in exc):
            if plain:
                f, c = mlmc.smoothed_exceedance(ds[f"{q}_fine"].values, T, 0), None
            else:
                f, c = mlmc.exceedance_pair(ds[f"{q}_fine"].values, ds[f"{q}_coarse"].values, T, level,
                                            m.smoothing_width, m.smoothing_rate)
            ef.append(f)
            ec.append(np.zeros_like(f) if c is None else c)
        fine = np.hstack([fine] + ef)
        coarse = np.hstack([coarse] + ec)
    ok = (ds.status_fine.values == 0) & (ds.status_coarse.values == 0) & np.isfinite(fine).all(axis=1)
    if level > 0 and not plain:
        ok &= np.isfinite(coarse).all(axis=1)
    coarse = None if (level == 0 or plain) else coarse[ok]
    return fine[ok], coarse, ds.work.values[ok], int(ds.sizes["sample"])


def open_levels(files) -> dict:
    """{(sigma_index, level, plain): dataset of its samples in sample order} from level files."""
    groups: dict = {}
    for f in files:
        with xr.open_dataset(f) as ds:
            ds = ds.load()
        key = (int(ds.sigma_index), int(ds.attrs["level"]), int(ds.attrs["plain"]))
        groups.setdefault(key, []).append(ds)
    out = {}
    for key, parts in groups.items():
        parts.sort(key=lambda d: int(d.attrs["start"]))
        cat = xr.concat(parts, dim="sample", data_vars="minimal", coords="minimal", compat="override",
                        combine_attrs="override") if len(parts) > 1 else parts[0]
        idx = cat.sample.values
        if not np.array_equal(idx, np.arange(idx.size)):
            raise ValueError(f"sigma index {key[0]}, level {key[1]}: the level files do not hold samples 0..n-1 "
                             f"exactly once")
        cat.attrs["cpu_time_s"] = float(sum(float(p.cpu_time_fine) + float(p.cpu_time_coarse) for p in parts))
        cat.attrs["cpu_time_fine_s"] = float(sum(float(p.cpu_time_fine) for p in parts))
        out[key] = cat
    return out


def level_statistics(cfg, levels: dict, sigma_index: int):
    """(LevelStats per level 0..L, samples drawn per level, datasets) of one sigma's multilevel samples."""
    stats, counts, dss = [], [], []
    for level in range(len(cfg.mlmc.cells)):
        ds = levels.get((sigma_index, level, 0))
        if ds is None:
            break
        st_f, st_c = ds.status_fine.values, ds.status_coarse.values  # the failure rule (physics.md 6.7)
        check_failed_fraction(np.where(st_f != 0, st_f, st_c), cfg.monte_carlo.max_failed_fraction,
                              f"multilevel samples failed at sigma index {sigma_index}, level {level}")
        fine, coarse, work, n = level_columns(cfg, ds, level)
        if fine.shape[0] < 2:
            raise ValueError(f"sigma index {sigma_index}, level {level}: fewer than 2 valid samples")
        stats.append(mlmc.level_stats(fine, coarse, work))
        counts.append(n)
        dss.append(ds)
    return stats, np.asarray(counts, dtype=np.int64), dss


# --------------------------------------------------------------------------------------------------
# Rounds
# --------------------------------------------------------------------------------------------------

def plan_round(cfg, sigma_index: int, round_index: int, previous: dict | None, files) -> dict:
    """The plan of round ``round_index`` (a plain dict, written as YAML): the targets N_l, the sample files
    they need (ranges per level) and the findings of the pass. Round 0 has no ``previous``."""
    m = cfg.mlmc
    if round_index == 0:
        targets = [int(m.initial_samples)] * int(m.start_levels)
        return _plan(sigma_index, 0, targets, {"done": False, "converged": False, "bias_ok": True,
                                              "added_level": False, "notes": []}, m.chunk_size, None)
    if previous is None or int(previous["round"]) != round_index - 1 or int(previous["sigma_index"]) != sigma_index:
        raise ValueError(f"--previous: expected the plan of round {round_index - 1}, sigma index {sigma_index}")
    if previous["done"]:
        plan = dict(previous)
        plan["round"] = round_index
        return plan
    step = current_step(cfg, sigma_index, open_levels(files), previous["targets"])
    findings = {"done": bool(step.done), "converged": bool(step.converged), "bias_ok": bool(step.bias_ok),
                "added_level": bool(step.added_level), "notes": list(step.notes),
                "bias": [float(b) for b in step.bias], "alpha": [float(a) for a in step.alpha],
                "beta": [float(b) for b in step.beta], "gamma": float(step.gamma)}
    return _plan(sigma_index, round_index, [int(t) for t in step.targets], findings, m.chunk_size, previous)


def current_step(cfg, sigma_index: int, levels: dict, targets) -> mlmc.Step:
    """One pass of the adaptive algorithm on the samples of ``levels`` (which must be exactly ``targets``)."""
    stats, counts, _ = level_statistics(cfg, levels, sigma_index)
    if counts.tolist() != [int(t) for t in targets]:
        raise ValueError(f"sigma index {sigma_index}: the level files hold {counts.tolist()} samples per level, "
                         f"the plan asked for {list(targets)}")
    eps = [s["eps"] for s in output_spec(cfg)]
    return mlmc.next_targets(stats, counts, eps, len(cfg.mlmc.cells), cfg.mlmc.initial_samples)


def _plan(sigma_index, round_index, targets, findings, chunk, previous):
    """The plan dict; its ranges are the previous plan's files plus the new samples of each level, from the
    previous target to the new one, cut at the multiples of ``chunk``."""
    ranges = {}
    for l, t in enumerate(targets):
        old = [list(r) for r in previous["ranges"].get(l, [])] if previous is not None else []
        have = old[-1][1] if old else 0
        ranges[l] = old + [list(r) for r in chunk_ranges(have, t, chunk)]
    return {"sigma_index": int(sigma_index), "round": int(round_index), "targets": list(targets),
            "ranges": ranges, **findings}


def plan_files(directory: str, plan: dict) -> list[str]:
    """The level files a plan needs, in (level, start) order."""
    return [level_file(directory, plan["sigma_index"], int(l), a, b)
            for l, rs in sorted(plan["ranges"].items(), key=lambda kv: int(kv[0])) for a, b in rs]


# --------------------------------------------------------------------------------------------------
# Product
# --------------------------------------------------------------------------------------------------

def _squared(units: str) -> str:
    """UDUNITS text of the square of ``units`` (K -> K2, s-1 -> s-2, 1 -> 1)."""
    if units == "1":
        return "1"
    sym, _, power = units.partition("-") if "-" in units else (units, "", "1")
    return f"{sym}{'-' if '-' in units else ''}{2 * int(power)}"


def _pad(rows, L, fill=np.nan):
    out = np.full((len(rows), L) + np.shape(rows[0])[1:], fill, dtype=np.float64)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def mlmc_product(cfg, files, plain_files=()) -> xr.Dataset:
    """``mlmc.nc`` from every sigma's level files (the samples of its last round) and, optionally, plain
    Monte Carlo files of the finest level (the reference)."""
    levels = open_levels(files)
    plain = open_levels(plain_files) if plain_files else {}
    spec = output_spec(cfg)
    T = thresholds(cfg)
    S = len(cfg.porosity.sigma)
    Lmax = len(cfg.mlmc.cells)
    K = len(spec)
    per = {k: [] for k in ("mean", "var", "kurt", "mean_fine", "var_fine", "cons")}
    value = np.full((S, K), np.nan)
    variance = np.full((S, K), np.nan)
    bias = np.full((S, K), np.nan)
    alpha = np.full((S, K), np.nan)
    beta = np.full((S, K), np.nan)
    gamma_w = np.full(S, np.nan)
    gamma_cpu = np.full(S, np.nan)
    n_drawn = np.zeros((S, Lmax), dtype=np.int64)
    n_valid = np.zeros((S, Lmax), dtype=np.int64)
    work = np.full((S, Lmax), np.nan)
    cpu = np.full((S, Lmax), np.nan)
    cpu_fine = np.full((S, Lmax), np.nan)
    converged = np.zeros(S, dtype=np.int8)
    bias_ok = np.zeros(S, dtype=np.int8)
    n_levels = np.zeros(S, dtype=np.int64)
    plain_mean = np.full((S, K), np.nan)
    plain_var = np.full((S, K), np.nan)
    plain_n = np.zeros(S, dtype=np.int64)
    for s in range(S):
        stats, counts, dss = level_statistics(cfg, levels, s)
        if not stats:
            raise ValueError(f"no level files for sigma index {s}")
        L = len(stats)
        n_levels[s] = L
        step = mlmc.next_targets(stats, counts, [x["eps"] for x in spec], Lmax, cfg.mlmc.initial_samples)
        converged[s], bias_ok[s] = step.converged, step.bias_ok
        value[s], variance[s] = mlmc.estimate(stats)
        bias[s], alpha[s], beta[s] = step.bias, step.alpha, step.beta
        per["mean"].append([st.mean for st in stats])
        per["var"].append([st.var for st in stats])
        per["kurt"].append([st.kurtosis for st in stats])
        per["mean_fine"].append([st.mean_fine for st in stats])
        per["var_fine"].append([st.var_fine for st in stats])
        per["cons"].append(mlmc.consistency(stats))
        n_drawn[s, :L] = counts
        n_valid[s, :L] = [st.n for st in stats]
        work[s, :L] = [st.cost for st in stats]
        cpu[s, :L] = [d.attrs["cpu_time_s"] / d.sizes["sample"] for d in dss]
        cpu_fine[s, :L] = [d.attrs["cpu_time_fine_s"] / d.sizes["sample"] for d in dss]
        gamma_w[s] = mlmc.fit_rate(work[s, :L])
        gamma_cpu[s] = mlmc.fit_rate(cpu[s, :L])
        ref = plain.get((s, Lmax - 1, 1))
        if ref is not None:
            f = level_columns(cfg, ref, Lmax - 1, plain=True)[0]
            plain_mean[s], plain_var[s], plain_n[s] = f.mean(axis=0), f.var(axis=0, ddof=1), f.shape[0]
    mean_l, var_l = _pad(per["mean"], Lmax), _pad(per["var"], Lmax)
    kurt_l, mean_f, var_f = _pad(per["kurt"], Lmax), _pad(per["mean_fine"], Lmax), _pad(per["var_fine"], Lmax)
    cons_l = _pad(per["cons"], Lmax)
    std_error = np.sqrt(variance)
    total_cpu = np.nansum(cpu * n_drawn, axis=1)
    # plain Monte Carlo on the finest level to the same sampling variance, from the measured variance of
    # P_L and the measured CPU time of one finest-grid run (the fine member of the finest level's samples)
    last = n_levels - 1
    var_PL = np.array([var_f[s, last[s]] for s in range(S)])
    cpu_PL = np.array([cpu_fine[s, last[s]] for s in range(S)])
    with np.errstate(divide="ignore", invalid="ignore"):
        plain_equiv_cpu = var_PL / variance * cpu_PL[:, None]
    data = {}
    kinds = {}
    for k, sp in enumerate(spec):
        kinds.setdefault(sp["name"], []).append(k)
    for name, ks in kinds.items():
        sp = spec[ks[0]]
        has_T = sp["threshold"] is not None
        q = sp["quantity"]
        units = "1" if sp["kind"] == "exceedance" else UNITS[q]
        what = (f"P[{q} > T_ig] (smoothed indicator, biweight width smoothing_width)" if sp["kind"] == "exceedance"
                else LONG[q])

        def put(var, arr, dims_tail, long, u=units):
            a = arr[:, ks] if arr.ndim == 2 else arr[:, :, ks]
            if not has_T:
                a = a[..., 0]
            dims = ("sigma",) + dims_tail + (("T_ig",) if has_T else ())
            data[var] = (dims, a, {"units": u, "long_name": long})

        put(name, value, (), f"MLMC estimate of E[{what}] on the finest level run")
        data[name][2].update({"ancillary_variables": f"{name}_std_error {name}_bias", "target_rmse": sp["eps"]})
        put(f"{name}_std_error", std_error, (), f"{name}: sampling standard error, sqrt(sum_l V_l / N_l)")
        put(f"{name}_bias", bias, (), f"{name}: estimated remaining bias, max(|E[Y_L]|, 2^-alpha |E[Y_L-1]|) / (2^alpha - 1)")
        put(f"{name}_alpha", alpha, (), f"{name}: weak rate alpha used (fitted on levels >= 1, floored at {mlmc.MIN_RATE})", "1")
        put(f"{name}_beta", beta, (), f"{name}: variance rate beta used (fitted on levels >= 1, floored at {mlmc.MIN_RATE})", "1")
        put(f"{name}_level_mean", mean_l, ("level",), f"{name}: mean of the correction Y_l = P_l - P_l-1")
        put(f"{name}_level_var", var_l, ("level",), f"{name}: variance V_l of the correction Y_l", _squared(units))
        put(f"{name}_fine_mean", mean_f, ("level",), f"{name}: mean of P_l on level l's grid")
        put(f"{name}_fine_var", var_f, ("level",), f"{name}: variance of P_l on level l's grid", _squared(units))
        put(f"{name}_kurtosis", kurt_l, ("level",), f"{name}: kurtosis of Y_l (> {mlmc.KURTOSIS_LIMIT:g}: its variance estimate is unreliable)", "1")
        put(f"{name}_consistency", cons_l, ("level",), f"{name}: |mean P_l-1 on level l-1 - on level l| / (3 standard errors) (> 1: the telescoping sum is broken)", "1")
        put(f"{name}_plain_cpu_equivalent", plain_equiv_cpu, (), f"{name}: CPU time plain Monte Carlo on the finest grid needs for the same sampling variance (measured variance of P_L and CPU time per finest-grid run)", "s")
        if plain:
            put(f"{name}_plain", plain_mean, (), f"{name}: plain Monte Carlo on the finest grid (the reference; exceedance: the indicator itself)")
            with np.errstate(divide="ignore", invalid="ignore"):
                put(f"{name}_plain_std_error", np.sqrt(plain_var / plain_n[:, None]), (), f"{name}: standard error of the plain Monte Carlo mean")
    data.update({
        "n_samples": (("sigma", "level"), n_drawn, {"units": "1", "long_name": "samples drawn per level (failed ones included)"}),
        "n_valid": (("sigma", "level"), n_valid, {"units": "1", "long_name": "samples used per level (both runs ok, every quantity finite)"}),
        "work_per_sample": (("sigma", "level"), work, {"units": "1", "long_name": "measured solver work per sample: cells x time steps, summed over its runs (the allocation's cost)"}),
        "cpu_time_per_sample": (("sigma", "level"), cpu, {"units": "s", "long_name": "measured CPU time per sample (its runs on both grids)"}),
        "cpu_time_per_fine_run": (("sigma", "level"), cpu_fine, {"units": "s", "long_name": "measured CPU time per run on level l's grid"}),
        "gamma_work": (("sigma",), gamma_w, {"units": "1", "long_name": "cost rate gamma fitted to work_per_sample (levels >= 1)"}),
        "gamma_cpu": (("sigma",), gamma_cpu, {"units": "1", "long_name": "cost rate gamma fitted to cpu_time_per_sample (levels >= 1)"}),
        "cpu_time": (("sigma",), total_cpu, {"units": "s", "long_name": "CPU time of all multilevel samples"}),
        "n_levels": (("sigma",), n_levels, {"units": "1", "long_name": "levels run (L + 1)"}),
        "converged": (("sigma",), converged, {"units": "1", "long_name": "1 if the stopping rule holds on these samples (no level needs more samples, bias test passed)",
                                              "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "not_converged converged"}),
        "bias_ok": (("sigma",), bias_ok, {"units": "1", "long_name": "0 if the bias test failed at the last level allowed (mlmc.cells): the estimate is not within its target RMSE",
                                          "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "bias_too_large bias_ok"}),
        "smoothing_width": (("level",), np.array([mlmc.smoothing_width(l, cfg.mlmc.smoothing_width, cfg.mlmc.smoothing_rate) for l in range(Lmax)]),
                            {"units": "K", "long_name": "width delta_l of the smoothed indicator on level l"}),
    })
    if plain:
        data["n_plain"] = (("sigma",), plain_n, {"units": "1", "long_name": "plain Monte Carlo realizations on the finest grid (valid)"})
    coords = {
        "sigma": ("sigma", np.asarray(cfg.porosity.sigma, dtype=np.float64), {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
        "level": ("level", np.arange(Lmax), {"units": "1", "long_name": "multilevel level"}),
        "cells": ("level", np.asarray(cfg.mlmc.cells), {"units": "1", "long_name": "cells of the level's grid"}),
        "T_ig": ("T_ig", T, {"units": "K", "long_name": "exceedance threshold"}),
    }
    ds = xr.Dataset(data, coords=coords, attrs=global_attrs(cfg, "hotspots multilevel Monte Carlo over grids"))
    ds.attrs.update({
        "method": "multilevel Monte Carlo (Giles 2015, Algorithm 1): coupled pairs of one bed on grids l and l-1, "
                  "N_l = ceil(2 eps^-2 sqrt(V_l/C_l) sum sqrt(V_k C_k)), bias test max(|E[Y_L]|, 2^-alpha |E[Y_L-1]|)/(2^alpha-1) < eps/sqrt(2)",
        "smoothing": "P[g > T]: G((g - T)/delta_l), G the integral of the biweight kernel on [-1, 1] (Giles, Nagapetyan & Ritter 2015); "
                     f"delta_l = {cfg.mlmc.smoothing_width:g} K 2^(-{cfg.mlmc.smoothing_rate:g} l), delta_l on the fine and delta_l-1 on the coarse member",
        "cost": "allocation cost: measured solver work (cells x steps per sample); CPU time recorded beside it",
        "beds": "one physical bed per sample (porosity.field.grain_size), its exact cell averages on both grids of the pair (pipeline/mlmc/runs.py coupled_fields)",
    })
    return ds

