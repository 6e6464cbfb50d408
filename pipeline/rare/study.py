"""Subset simulation on the solver (physics.md 6.5): performance functions, level files and the product.

The random input of one realization is the standard-normal vector z (one entry per cell; for a physical
bed the normals behind its grains, :func:`pipeline.run.fields.field_normals`) behind its porosity field,
mapped to alpha_s by :func:`pipeline.run.fields.porosity_from_normals` so that its law is that of the plain
Monte Carlo sampler: for white noise the inverse-CDF map of the truncated marginal
(exact); for correlated fields the untruncated Gaussian field, with truncation part of the event
(a field outside the bounds has g = -inf and is not run), and P[E] = P[E and inside] / P[inside] with
P[inside] estimated from level 0 (whose samples are unconditioned).

Performance functions (one is chosen by ``rare_event.performance``; both are recorded for every sample):

- ``T_ps_max``: max over bed cells and all time steps of T_ps, the solver's exact per-step accumulator
  ``T_ps_max``, which only counts a cell while it holds bed material (inflow_fraction < 0.5, physics.md 6.4).
- ``front_probe``: the front-following probe of the products (physics.md 11): each realization's peak
  T_ps within analysis.probe.front_window of its own front at t_h, the front being where its alpha_s, scanned from the
  piston, first falls below the level halfway between the mean alpha_s and the compacted alpha_s. The
  plain Monte Carlo products take the compacted value from the ensemble mean at t_h; here it is taken
  from the uniform mean bed (one deterministic run), since subset simulation has no unconditioned
  ensemble beyond level 0.

A failed realization (status != 0) has g = -inf, so a chain never moves to it, and is counted; the
product divides by the level-0 fraction of runs that did not fail, so P is conditioned on success like
every estimator's (physics.md 6.7), and refuses above monte_carlo.max_failed_fraction of failed runs in
any level.

Workflow structure: a level's Markov chains start from the previous level's samples, so levels run one
after the other: one job per (sigma, level) reads the previous level's file and writes its own
(``results/<study>/rare/sigma_<s>/level_<l>.nc``), the grid of max_levels jobs per sigma is static, and a
level after the stopping rule fired copies its predecessor without solver runs. Within a level, level 0
is one batch of N independent runs and each of the N_s - 1 chain steps is one batch of N_c = p0 N
lanes (the chains of a level advance together). A level is not split into several jobs: the sigma
values' chains of jobs already keep the cores busy, and the pCN scale adaptation uses the acceptance of
all chains at each step. Random numbers: ``SeedSequence(seed, spawn_key=(sigma_index, RARE_TAG, level,
index))`` per level-0 sample and per chain, distinct from the plain Monte Carlo keys (sigma_index,
realization); the solver is lane-independent, so the bits do not depend on the batching.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import xarray as xr

from . import subset as rare
from ..config import RARE_PERFORMANCES as PERFORMANCES
from ..errors import check_failed_count
from ..run.fields import field_normals, porosity_from_normals
from ..run.netcdf import BED_RULE, global_attrs
from ..run.parameters import probe_frame

#: Spawn-key tag of the subset-simulation streams (issue number 13; plain Monte Carlo keys have length 2).
RARE_TAG = 13
#: Realizations per solver call (bounds the memory of the saved frames; lanes are independent).
BATCH = 128
G_META = {
    "T_ps_max": f"max over bed cells ({BED_RULE}) and all steps of T_ps",
    "front_probe": "peak T_ps within analysis.probe.front_window (whole cells) of the realization's own front at t_h",
}


_FRONT_LEVEL: dict = {}


def front_level(cfg) -> float:
    """alpha_s level of the front: halfway between the mean and the compacted alpha_s of the mean bed at t_h."""
    key = cfg.to_yaml()
    if key not in _FRONT_LEVEL:
        _FRONT_LEVEL[key] = mean_bed_front_level(cfg, _solve(cfg, mean_bed(cfg), threads=1))
    return _FRONT_LEVEL[key]


def mean_bed(cfg) -> np.ndarray:
    """The uniform mean bed alpha_s = porosity.mean as a field (nx, 1)."""
    return np.full((cfg.grid.cells, 1), cfg.porosity.mean)


def mean_bed_front_level(cfg, out, lane: int = 0) -> float:
    """:func:`front_level` from a solver result (of :func:`_solve`) whose lane ``lane`` is the mean bed."""
    from ..products.front import first_bed_cell, front_levels

    k_h = probe_frame(cfg)
    a_h = out["frames"][0, k_h, :, lane]
    start = first_bed_cell(out["frames"][2, k_h, :, lane])
    if start >= a_h.size:  # no bed material left at t_h (a failed mean bed): no front level
        return math.nan
    return front_levels(a_h, cfg.porosity.mean, start)[1]


#: the saved fields of a run of the performance functions, in the order of its frames
SOLVE_FIELDS = ("alpha_s", "T_ps", "inflow_fraction")


def _solve(cfg, alpha, threads, labels=None):
    """:func:`pipeline.run.simulate.run_batch` of the fields ``alpha`` (nx, R), saving ``SOLVE_FIELDS``."""
    from ..run.simulate import run_batch

    return run_batch(cfg, alpha, threads, labels, SOLVE_FIELDS)


def evaluate_fields(cfg, alpha: np.ndarray, threads: int = 1, with_mean_bed: bool = False, labels=None) -> dict:
    """Both performance functions of the fields ``alpha`` (nx, R): dict of (R,) arrays and ``status``, and the
    per-realization ``rate_integral`` (R,) and ``residence_time`` (T_ig, R) of pipeline.products.blocks (NaN where a
    realization failed).

    ``with_mean_bed``: the mean bed runs as one more lane of the first batch, and the front level is taken from
    it (the value :func:`front_level` gives, without a solver call of its own: lanes are independent, so its bits
    are those of a run alone).  Worth it where the batches are small, since a batch is padded to whole vectors.
    ``labels`` (R,): the lanes' names for the tests' fault injection (:func:`pipeline.run.simulate.run_batch`).
    """
    from ..products.front import front_peak, window_half_cells
    from ..products.blocks import rate_integral, residence_time

    n = alpha.shape[1]
    half = window_half_cells(cfg.analysis.probe.front_window, cfg.dx)
    extra = int(with_mean_bed and cfg.to_yaml() not in _FRONT_LEVEL)
    level = None if extra else front_level(cfg)
    k_h = probe_frame(cfg)
    res = {"T_ps_max": np.full(n, -np.inf), "front_probe": np.full(n, -np.inf),
           "status": np.zeros(n, dtype=np.int32), "rate_integral": np.full(n, np.nan),
           "residence_time": np.full((len(cfg.analysis.T_ig), n), np.nan)}
    for b0 in range(0, n, BATCH):
        sl = slice(b0, min(b0 + BATCH, n))
        fields = np.ascontiguousarray(alpha[:, sl])
        lanes = None if labels is None else list(labels[sl])
        if extra and b0 == 0:
            fields = np.concatenate([mean_bed(cfg), fields], axis=1)
            lanes = None if lanes is None else ["mean bed"] + lanes
        out = _solve(cfg, fields, threads, lanes)
        if extra and b0 == 0:
            level = _FRONT_LEVEL[cfg.to_yaml()] = mean_bed_front_level(cfg, out, 0)
            out = {k: (v[..., 1:] if isinstance(v, np.ndarray) else v) for k, v in out.items()}
        m = sl.stop - sl.start
        st = out["status"][:m]
        res["rate_integral"][sl] = np.where(st == 0, rate_integral(out["rate_int"][:, :m], cfg.dx, axis=0), np.nan)
        res["residence_time"][:, sl] = np.where(st == 0, residence_time(out["longest_above"][:, :, :m], axis=1),
                                                np.nan)
        tmax = out["T_ps_max"][:, :m].max(axis=0)  # the accumulator counts bed material only
        a_h, T_h, f_h = (out["frames"][q, k_h, :, :m] for q in range(3))
        peak = np.full(m, -np.inf)
        for r in np.flatnonzero(st == 0):
            _, p = front_peak(a_h[:, r], T_h[:, r], f_h[:, r], level, half)
            if np.isfinite(p):
                peak[r] = p
        res["T_ps_max"][sl] = np.where(st == 0, tmax, -np.inf)
        res["front_probe"][sl] = peak
        res["status"][sl] = st
    return res


class SolverPerformance:
    """g(z) for subset simulation: z (m, nx) -> the chosen performance; keeps both values and counts.

    Fields outside the truncation bounds (correlated fields only) get g = -inf without a solver run.
    """

    def __init__(self, cfg, sigma_index: int, threads: int = 1):
        self.cfg, self.sigma_index, self.threads = cfg, sigma_index, threads
        self.which = cfg.rare_event.performance
        self.reset()

    def reset(self):
        self.n_runs = self.n_failed = self.n_outside = 0
        self.wall = 0.0
        self.records: list[dict] = []

    def fields(self, z):
        por = self.cfg.porosity
        return porosity_from_normals(z, por.mean, por.sigma[self.sigma_index], por.field.type,
                                     por.field.correlation_length, self.cfg.dx, tuple(por.bounds),
                                     grain_size=por.field.grain_size, length=self.cfg.grid.length,
                                     cells=self.cfg.grid.cells)

    def __call__(self, z):
        alpha, inside = self.fields(z)
        m = z.shape[0]
        rec = {k: np.full(m, -np.inf) for k in PERFORMANCES}
        rec["status"] = np.zeros(m, dtype=np.int32)
        idx = np.flatnonzero(inside)
        if idx.size:
            t0 = _time.perf_counter()
            res = evaluate_fields(self.cfg, np.ascontiguousarray(alpha[idx].T), self.threads)
            self.wall += _time.perf_counter() - t0
            for k in rec:
                rec[k][idx] = res[k]
        self.n_runs += idx.size
        self.n_outside += m - idx.size
        self.n_failed += int((rec["status"] != 0).sum())
        self.records.append(rec)
        return rec[self.which]


def streams(cfg, sigma_index: int) -> rare.SeededStreams:
    seed = cfg.rare_event.seed if cfg.rare_event.seed is not None else cfg.monte_carlo.seed
    return rare.SeededStreams(seed, (sigma_index, RARE_TAG))


# --------------------------------------------------------------------------------------------------
# Level files
# --------------------------------------------------------------------------------------------------

def levels_from_dataset(ds: xr.Dataset) -> list[rare.Level]:
    """The levels of a level file; the last level carries its samples z."""
    n_levels = ds.sizes["level"]
    out = []
    for i in range(n_levels):
        nc = int(ds.n_chains.values[i])
        g = ds.g.values[i].reshape(nc, -1)
        z = ds.z.values.reshape(nc, g.shape[1], -1) if i == n_levels - 1 else None
        out.append(rare.Level(float(ds.threshold.values[i]), g, z, float(ds.scale.values[i]),
                              float(ds.acceptance.values[i]), int(ds.n_runs.values[i])))
    return out


def _level_dataset(cfg, sigma_index, levels, per_level, z_last, stopped, wall):
    n = cfg.rare_event.n_per_level
    L = len(levels)

    def stack(key, dtype=float):
        return np.array([p[key] for p in per_level], dtype=dtype)

    data = {
        "g": (("level", "sample"), np.stack([lev.g.reshape(-1) for lev in levels]),
              {"units": "K", "long_name": f"performance used by the chains: {G_META[cfg.rare_event.performance]}"}),
        "threshold": (("level",), np.array([lev.threshold for lev in levels]),
                      {"units": "K", "long_name": "conditioning threshold b_j of the level (-inf at level 0)"}),
        "n_chains": (("level",), np.array([lev.g.shape[0] for lev in levels], dtype=np.int64),
                     {"units": "1", "long_name": "Markov chains of the level (level 0: independent samples)"}),
        "scale": (("level",), np.array([lev.scale for lev in levels]),
                  {"units": "1", "long_name": "pCN scale lambda at the end of the level"}),
        "acceptance": (("level",), np.array([lev.acceptance for lev in levels]),
                       {"units": "1", "long_name": "acceptance rate of the chain moves"}),
        "n_runs": (("level",), stack("n_runs", np.int64), {"units": "1", "long_name": "solver runs of the level"}),
        "n_failed": (("level",), stack("n_failed", np.int64), {"units": "1", "long_name": "failed solver runs (g = -inf)"}),
        "n_outside": (("level",), stack("n_outside", np.int64),
                      {"units": "1", "long_name": "samples outside the truncation bounds (g = -inf, not run)"}),
        "wall_time": (("level",), stack("wall"), {"units": "s", "long_name": "solver wall time of the level"}),
        "z": (("sample", "cell" if cfg.porosity.field.grain_size is None else "normal"), z_last,
              {"units": "1", "long_name": "standard-normal input of the last level's samples (per cell; for a "
                                          "physical bed the normals behind its grains)"}),
    }
    for k in PERFORMANCES:
        data[f"g_{k}"] = (("level", "sample"), np.stack([p[k] for p in per_level]),
                          {"units": "K", "long_name": G_META[k]})
    ds = xr.Dataset(data, coords={
        "level": ("level", np.arange(L), {"units": "1", "long_name": "subset-simulation level"}),
        "sample": ("sample", np.arange(n), {"units": "1", "long_name": "sample, chain-major (chain, step)"}),
        "sigma": ((), cfg.porosity.sigma[sigma_index], {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
        "sigma_index": ((), sigma_index, {"units": "1"}),
    }, attrs=global_attrs(cfg, f"hotspots subset simulation, sigma index {sigma_index}, levels 0..{L - 1}"))
    ds.attrs.update({"stopped": int(stopped), "performance": cfg.rare_event.performance,
                     "front_level": front_level(cfg), "method": "subset simulation (Au & Beck 2001), pCN chains "
                     "with adaptive scale (Papaioannou et al. 2015)", "wall_time_s": wall})
    return ds


def _per_level_from(ds):
    out = []
    for i in range(ds.sizes["level"]):
        p = {k: ds[f"g_{k}"].values[i] for k in PERFORMANCES}
        for k in ("n_runs", "n_failed", "n_outside"):
            p[k] = int(ds[k].values[i])
        p["wall"] = float(ds.wall_time.values[i])
        out.append(p)
    return out


def _stop(cfg, levels):
    re = cfg.rare_event
    return rare.should_stop(levels, re.p0, max(re.T_ig), re.p_min, re.max_levels)


def run_level(cfg, sigma_index: int, level: int, previous: xr.Dataset | None, threads: int = 1) -> xr.Dataset:
    """Level ``level`` of the subset simulation of one sigma, from the previous level's dataset."""
    re = cfg.rare_event
    perf = SolverPerformance(cfg, sigma_index, threads)
    st = streams(cfg, sigma_index)
    t0 = _time.perf_counter()
    if level == 0:
        if previous is not None:
            raise ValueError("level 0 takes no previous level file")
        lev = rare.first_level(perf, field_normals(cfg.porosity, cfg.grid.cells, cfg.grid.length),
                               re.n_per_level, st)
        levels, per_level = [lev], []
    else:
        if previous is None or previous.sizes["level"] > level or int(previous.sigma_index) != sigma_index:
            raise ValueError(f"--previous: expected the level file of level {level - 1}, sigma index {sigma_index}")
        levels = levels_from_dataset(previous)
        per_level = _per_level_from(previous)
        if previous.attrs.get("stopped") or _stop(cfg, levels):
            ds = previous.copy()
            ds.attrs["stopped"] = 1
            return ds
        lev = rare.next_level(levels[-1], re.p0, perf, st, len(levels))
        levels.append(lev)
    recs = perf.records
    cat = {k: np.concatenate([r[k] for r in recs]) for k in PERFORMANCES}
    if level == 0:
        g_lv = {k: cat[k] for k in PERFORMANCES}
    else:  # chain states: column 0 = seeds (previous values), then one batch per step, accepted or kept
        g_lv = {}
        prev_flat = {k: per_level[-1][k] for k in PERFORMANCES}
        b, seeds, _ = rare.select_seeds(levels[-2], re.p0)
        nc, ns = lev.g.shape
        steps = {k: cat[k].reshape(ns - 1, nc) for k in PERFORMANCES}
        chosen = steps[re.performance]
        for k in PERFORMANCES:
            arr = np.empty((nc, ns))
            arr[:, 0] = prev_flat[k][seeds]
            for i in range(1, ns):
                acc = chosen[i - 1] > b
                arr[:, i] = np.where(acc, steps[k][i - 1], arr[:, i - 1])
            g_lv[k] = arr.reshape(-1)
    per_level.append({**g_lv, "n_runs": perf.n_runs, "n_failed": perf.n_failed, "n_outside": perf.n_outside,
                      "wall": perf.wall})
    z_last = levels[-1].z.reshape(re.n_per_level, -1)
    wall = _time.perf_counter() - t0
    return _level_dataset(cfg, sigma_index, levels, per_level, z_last, _stop(cfg, levels), wall)


# --------------------------------------------------------------------------------------------------
# Product
# --------------------------------------------------------------------------------------------------

def estimate_curve(cfg, levels: list[rare.Level], T_ig, n_outside0: int = 0, n_failed0: int = 0) -> dict:
    """P, CoV, 95 % interval and level index at each T_ig, conditioned on the run's success and, for
    correlated fields, on the field lying inside the bounds.

    Failed runs and fields outside have g = -inf, so the levels estimate P[E and inside and success];
    P[E | inside, success] = that / q, q = the fraction of the level-0 samples inside the bounds whose run
    did not fail (physics.md 6.5, 6.7; 1 for white noise without failures); its relative variance
    (1 - q)/(N q) is added to the CoV^2.
    """
    n = levels[0].g.size
    q = (n - n_outside0 - n_failed0) / n
    out = {k: np.full(len(T_ig), np.nan) for k in ("P", "CoV", "P_lo", "P_hi")}
    out["level"] = np.zeros(len(T_ig), dtype=np.int64)
    for i, t in enumerate(T_ig):
        e = rare.estimate(levels, t)
        cov2 = (e.cov ** 2 if np.isfinite(e.cov) else math.nan) + ((1 - q) / (n * q) if q < 1 else 0.0)
        P = e.P / q
        out["P"][i] = P
        out["level"][i] = e.level
        if e.P > 0:
            w = rare.Z95 * math.sqrt(math.log1p(cov2))
            out["CoV"][i], out["P_lo"][i], out["P_hi"][i] = math.sqrt(cov2), P * math.exp(-w), P * math.exp(w)
        else:
            out["P_lo"][i] = 0.0
    return out


def rare_product(cfg, level_files) -> xr.Dataset:
    """rare_events.nc: dims (sigma, T_ig) and (sigma, level) from the last level file of every sigma."""
    parts = []
    for f in level_files:
        with xr.open_dataset(f) as ds:
            parts.append(ds.load())
    parts.sort(key=lambda d: int(d.sigma_index))
    idx = [int(d.sigma_index) for d in parts]
    if idx != list(range(len(cfg.porosity.sigma))):
        raise ValueError(f"rare-product needs one level file per sigma index 0..{len(cfg.porosity.sigma) - 1}, got {idx}")
    T_ig = np.asarray(cfg.rare_event.T_ig, float)
    S, K = len(parts), len(T_ig)
    L = max(d.sizes["level"] for d in parts)
    P, cov, lo, hi = (np.full((S, K), np.nan) for _ in range(4))
    lev_used = np.zeros((S, K), dtype=np.int64)
    thr = np.full((S, L), np.nan)
    acc = np.full((S, L), np.nan)
    runs_l = np.zeros((S, L), dtype=np.int64)
    n_runs, n_failed, n_levels, wall, stopped = (np.zeros(S) for _ in range(5))
    for s, d in enumerate(parts):
        levels = levels_from_dataset(d)
        for lv in range(d.sizes["level"]):  # the failure rule of every estimator, per level (physics.md 6.7)
            check_failed_count(int(d.n_failed.values[lv]), int(d.n_runs.values[lv]),
                               cfg.monte_carlo.max_failed_fraction,
                               f"subset-simulation runs failed at sigma index {int(d.sigma_index)}, level {lv}")
        c = estimate_curve(cfg, levels, T_ig, int(d.n_outside.values[0]), int(d.n_failed.values[0]))
        P[s], cov[s], lo[s], hi[s], lev_used[s] = c["P"], c["CoV"], c["P_lo"], c["P_hi"], c["level"]
        nl = d.sizes["level"]
        thr[s, :nl] = d.threshold.values
        acc[s, :nl] = d.acceptance.values
        runs_l[s, :nl] = d.n_runs.values
        n_runs[s], n_failed[s], n_levels[s] = d.n_runs.values.sum(), d.n_failed.values.sum(), nl
        wall[s], stopped[s] = d.wall_time.values.sum(), d.attrs.get("stopped", 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mc_equiv = (1 - P) / (P * cov ** 2)
    perf = cfg.rare_event.performance
    data = {
        "P": (("sigma", "T_ig"), P, {"units": "1", "long_name": f"P[g > T_ig], g = {G_META[perf]} (subset simulation)"}),
        "CoV": (("sigma", "T_ig"), cov, {"units": "1", "long_name": "Au-Beck coefficient of variation (chain correlation "
                                                                    "included, inter-level correlation neglected)"}),
        "P_lo": (("sigma", "T_ig"), lo, {"units": "1", "long_name": "95 % interval, lower (log-normal)"}),
        "P_hi": (("sigma", "T_ig"), hi, {"units": "1", "long_name": "95 % interval, upper (log-normal); NaN where "
                                                                      "P = 0 (threshold not reached)"}),
        "level_used": (("sigma", "T_ig"), lev_used, {"units": "1", "long_name": "level the estimate is read from"}),
        "mc_equivalent_runs": (("sigma", "T_ig"), mc_equiv, {"units": "1", "long_name": "plain Monte Carlo runs for "
                                                                                       "the same CoV, (1 - P)/(P CoV^2)"}),
        "level_threshold": (("sigma", "level"), thr, {"units": "K", "long_name": "intermediate threshold b_j (-inf: level 0)"}),
        "level_acceptance": (("sigma", "level"), acc, {"units": "1", "long_name": "chain acceptance rate"}),
        "level_runs": (("sigma", "level"), runs_l, {"units": "1", "long_name": "solver runs per level"}),
        "n_runs": (("sigma",), n_runs.astype(np.int64), {"units": "1", "long_name": "solver runs in all"}),
        "n_failed": (("sigma",), n_failed.astype(np.int64), {"units": "1", "long_name": "failed solver runs (g = -inf: "
                                                                                       "rejected chain moves; P is "
                                                                                       "conditioned on success)"}),
        "n_levels": (("sigma",), n_levels.astype(np.int64), {"units": "1", "long_name": "levels run"}),
        "stopped": (("sigma",), stopped.astype(np.int8), {"units": "1", "long_name": "1 if the stopping rule fired "
                                                                                     "before max_levels"}),
        "wall_time": (("sigma",), wall, {"units": "s", "long_name": "solver wall time"}),
    }
    coords = {
        "sigma": ("sigma", np.array([float(d.sigma) for d in parts]), {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
        "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold temperature"}),
        "level": ("level", np.arange(L), {"units": "1", "long_name": "subset-simulation level"}),
    }
    out = xr.Dataset(data, coords=coords, attrs=global_attrs(cfg, "hotspots rare-event probabilities (subset simulation)"))
    out.attrs.update({
        "performance": perf, "method": parts[0].attrs["method"], "p0": cfg.rare_event.p0,
        "n_per_level": cfg.rare_event.n_per_level,
        "input_map": ("white noise: inverse-CDF map of the truncated normal marginal (exact law of the rejection sampler); "
                      "correlated fields: truncation as part of the event, P divided by the level-0 fraction inside the bounds"),
        "bed_material": f"T_ps_max counts a cell only while it holds bed material ({BED_RULE}); the front "
                        "probe searches the front from the first bed cell",
        "interval": "log-normal: P exp(+-1.96 sqrt(log(1 + CoV^2)))",
    })
    return out


# --------------------------------------------------------------------------------------------------
# Plain Monte Carlo of the same performance functions (reference for the comparison and the figure)
# --------------------------------------------------------------------------------------------------

def plain_mc_dataset(cfg, sigma_index: int, start: int, count: int, threads: int = 1) -> xr.Dataset:
    """Both performance functions for plain Monte Carlo realizations start..start+count-1, fields drawn by the
    rejection sampler with the study's seeds (the same fields as the Monte Carlo chunks)."""
    from ..run.simulate import sample_fields

    real = np.arange(start, start + count)
    alpha, _ = sample_fields(cfg, sigma_index, real)
    t0 = _time.perf_counter()
    res = evaluate_fields(cfg, alpha, threads, labels=[f"{sigma_index}:{r}" for r in real])
    wall = _time.perf_counter() - t0
    data = {f"g_{k}": (("realization",), res[k], {"units": "K", "long_name": G_META[k]}) for k in PERFORMANCES}
    data["status"] = (("realization",), res["status"], {"units": "1", "long_name": "realization status (0 ok)"})
    ds = xr.Dataset(data, coords={
        "realization": ("realization", real, {"standard_name": "realization", "units": "1"}),
        "sigma": ((), cfg.porosity.sigma[sigma_index], {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
        "sigma_index": ((), sigma_index, {"units": "1"}),
    }, attrs=global_attrs(cfg, f"hotspots plain Monte Carlo of the rare-event performance functions, sigma index {sigma_index}"))
    ds.attrs.update({"wall_time_s": wall, "front_level": front_level(cfg)})
    return ds


def mc_exceedance(files, performance, T_ig) -> dict:
    """{sigma: (k, n, P, lo, hi)} from plain_mc files (g_<performance>) or Monte Carlo chunk files (T_ps_max),
    over the realizations that did not fail (``n`` counts them)."""
    from ..products.stats import wilson_interval

    g_by_sigma: dict = {}
    for f in files:
        with xr.open_dataset(f) as ds:
            sig = round(float(ds.sigma), 12)
            ok = ds.status.values == 0  # failed realizations are left out (physics.md 6.7)
            if f"g_{performance}" in ds:
                g = ds[f"g_{performance}"].values[ok]
            elif performance == "T_ps_max" and "T_ps_max" in ds:
                g = ds.T_ps_max.values[ok].max(axis=1)  # bed-only accumulator
            else:
                continue
            g_by_sigma.setdefault(sig, []).append(g)
    out = {}
    for sig, gs in g_by_sigma.items():
        g = np.concatenate(gs)
        k = np.array([(g > t).sum() for t in T_ig])
        n = np.full_like(k, g.size)
        lo, hi = wilson_interval(k, n)
        out[sig] = (k, n, k / g.size, lo, hi)
    return out
