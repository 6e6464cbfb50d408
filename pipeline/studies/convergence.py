"""Mesh-convergence study of the hot-spot excess (physics.md 9.12; docs/finite_rate.md).

The deterministic uniform bed is run at several grids, for F0 and for F2 at several multiples of the
configured rate, and each run is reduced to the quantities whose convergence is claimed:

- ``excess``: the peak hot-spot excess max (T_ps - T_c) over the output frames and over bed material,
  i.e. cells with x > v_p t + ``margin`` (the bed's left edge, the piston face, moves at v_p on the fixed
  grid; material left of it entered through the piston face) at times t >= ``t_min``;
- ``E_hs``: the hot-spot heat per unit solid mass behind the front at t_end (median over the compacted bed
  material, between the piston face + margin and the middle of the way to the front);
- ``front_speed``: least-squares speed of the mid-level crossing of alpha_s over the last half of the run,
  and ``front_speed_first``/``front_speed_last`` over its two quarters (a steady front has equal ones);
- ``front_width``: distance between the 10 % and the 90 % crossings of alpha_s at t_end, between
  alpha_s0 and the compacted value ``alpha_s1`` (the same median as E_hs);

every crossing is the front of pipeline.products.front (:func:`~pipeline.products.front.front_position`: the
first fall below the level from the piston side, searched from the bed region, interpolated), and the
mid level that of :func:`~pipeline.products.front.front_levels` (halfway to the compacted maximum);
- ``P1``: the mixture stress behind the front (same median).

The observed order from three successive grids (ratio 2) is p = log2((f1 - f2)/(f2 - f3)), the Richardson
estimate f3 + (f3 - f2)/(2^p - 1) (meaningful where p > 0 and the differences have one sign).

The Monte Carlo part runs the same realizations on every grid of ``mc_cells``. With a physical bed
(``porosity.field.grain_size``) each grid takes the cell averages of the same beds (pipeline/run/fields.py), so
the per-realization quantities can be compared pathwise: for g the bed peak T_ps (the maximum of the exact
T_ps_max accumulator over the bed) and the front-following peak, E|g_l - g_(l-1)| and Var(g_l - g_(l-1))
per pair of successive grids, their observed decay rates log2 of the ratio of successive pairs'
values, and P[g > T_ig] on each grid (:func:`pathwise_changes`, :func:`paired_probability_change`).
The front-following window is the study's ``analysis.probe.front_window``, as in the products.
"""
from __future__ import annotations

import math

import numpy as np

from ..config import CONVERGENCE_FLOWS


def _bed_start(x, x_b):
    """Index of the first cell of the bed region x > x_b (m): where the front search starts."""
    return int(np.searchsorted(x, x_b, side="right"))


def _speed(t, pos):
    ok = np.isfinite(pos)
    if ok.sum() < 3:
        return math.nan
    return float(np.polyfit(t[ok], pos[ok], 1)[0])


def run_metrics(ds, alpha_s0, v_p, margin=1.0e-3, t_min=4.0e-6):
    """The metrics of the module docstring from one deterministic dataset with fields alpha_s, p, T_ps,
    T_c and E_hs (dims x, t)."""
    from ..products.front import front_levels, front_position

    x = ds.x.values
    t = ds.t.values
    a = ds.alpha_s.transpose("x", "t").values
    t_end = t[-1]
    x_b = v_p * t_end + margin
    bed = x > x_b
    start = _bed_start(x, x_b)
    a_end = a[:, -1]
    a_max, mid_level = front_levels(a_end, alpha_s0, start)
    x_mid = front_position(a_end, x, mid_level, start)
    behind = bed & (x < x_b + 0.5 * (x_mid - x_b))
    if not behind.any():
        behind = bed & (x < x_mid)
    alpha_s1 = float(np.median(a_end[behind]))
    lev = lambda f: alpha_s0 + f * (alpha_s1 - alpha_s0)  # noqa: E731
    x10 = front_position(a_end, x, lev(0.1), start)
    x90 = front_position(a_end, x, lev(0.9), start)
    sel = t >= 0.5 * t_end
    pos = np.array([front_position(a[:, k], x, lev(0.5), _bed_start(x, v_p * t[k] + margin))
                    for k in range(t.size)])
    half = t >= 0.75 * t_end
    speed = _speed(t[sel], pos[sel])
    speed_first = _speed(t[sel & ~half], pos[sel & ~half])
    speed_last = _speed(t[half], pos[half])
    ex = (ds.T_ps - ds.T_c).transpose("x", "t").values
    region = (x[:, None] > v_p * t[None, :] + margin) & (t[None, :] >= t_min)
    ex_r = np.where(region, ex, -np.inf)
    k = int(np.argmax(ex_r))
    i, n = np.unravel_index(k, ex_r.shape)
    E_hs = float(np.median(ds.E_hs.transpose("x", "t").values[behind, -1]))
    P1 = float(np.median(ds.p.transpose("x", "t").values[behind, -1]))
    return dict(excess=float(ex_r[i, n]), excess_x=float(x[i]), excess_t=float(t[n]), E_hs=E_hs,
                front_speed=speed, front_speed_first=speed_first, front_speed_last=speed_last,
                front_width=float(x10 - x90), alpha_s1=alpha_s1, P1=P1)


def observed_order(f):
    """Observed orders p_k from successive triples of a sequence on grids refined by 2 (NaN where the
    differences change sign or vanish)."""
    f = np.asarray(f, float)
    out = np.full(f.size, np.nan)
    for k in range(2, f.size):
        d1 = f[k - 2] - f[k - 1]
        d2 = f[k - 1] - f[k]
        if d1 != 0 and d2 != 0 and d1 * d2 > 0:
            out[k] = math.log2(d1 / d2)
    return out


def richardson(f, p):
    """Richardson estimate from the two finest values with order p (NaN if p is not positive)."""
    f = np.asarray(f, float)
    if not (p > 0) or f.size < 2:
        return math.nan
    return float(f[-1] + (f[-1] - f[-2]) / (2.0 ** p - 1.0))


def deterministic_config(cfg, cells, flow, rate_factor, cfl=None, shell_nodes=None, velocity=None):
    """The uniform-bed (porosity: null) deterministic variant of ``cfg`` at ``cells`` cells, ``flow`` and
    mu_acc times ``rate_factor`` (F2), with the fields the metrics need; with ``shell_nodes`` the pore-shell model
    (hotspot.model: shell) on that many radial nodes, with ``velocity`` that piston velocity (m/s)."""
    from ..config import config_from_dict

    d = cfg.to_dict()
    d["hotspot"]["pore_radius"] = cfg.resolved_pore_radius  # 'grain' needs the porosity block dropped here
    d["porosity"] = None
    d["grid"]["cells"] = int(cells)
    d["model"]["flow"] = flow
    d["model"]["compaction"]["mu_acc"] = float(cfg.model.mu_acc) * float(rate_factor)
    if cfg.model.tau:
        d["model"]["compaction"]["tau"] = float(cfg.model.tau) / float(rate_factor)
    if cfl is not None:
        d["model"]["cfl"] = float(cfl)
    if shell_nodes is not None:
        d["hotspot"]["model"] = "shell"
        d["hotspot"]["shell"]["nodes"] = int(shell_nodes)
    if velocity is not None:
        d["boundary"]["left"]["velocity"] = float(velocity)
    d["output"]["fields"] = ["alpha_s", "p", "T_ps", "T_c", "E_hs"]
    d["output"]["dtype"] = "float64"
    return config_from_dict(d)


def deterministic_row(cfg, cells, flow, rate_factor, cfl=None, shell_nodes=None, velocity=None):
    """Metrics (run_metrics) and wall time of one deterministic run; with ``shell_nodes`` also the shell's first
    runaway (``runaway_time`` s and ``runaway_x`` m, NaN: none)."""
    import time

    from ..run.simulate import deterministic_dataset

    c = deterministic_config(cfg, cells, flow, rate_factor, cfl, shell_nodes, velocity)
    t0 = time.perf_counter()
    ds = deterministic_dataset(c)
    m = run_metrics(ds, c.initial.alpha_s, float(c.boundary.left.velocity or 0.0))
    m["wall_time"] = time.perf_counter() - t0
    if shell_nodes is not None:
        m["runaway_time"] = float(ds["runaway_time"].values)
        m["runaway_x"] = float(ds["runaway_x"].values)
    return m


# ----------------------------------------------------------------------------------------------------
# The study (``hotspots convergence``): configs/convergence.yaml is a study config plus a ``convergence:``
# block, whose keys and defaults are rows of the config table (pipeline/config.py ``KEYS``).
# ----------------------------------------------------------------------------------------------------

#: the per-realization quantities compared pathwise between grids
QUANTITIES = ("bed_peak", "front_peak")


def load_study(path, overrides=()):
    """(Config, study dict) from a convergence YAML: the ``convergence:`` block is split off and checked,
    the rest is an ordinary study config. ``overrides`` of the form ``convergence.<key>=<value>`` set a key of
    the block, the others apply to the study config."""
    from pathlib import Path

    from ..config import ConfigError, config_from_dict, convergence_block, parse_override, yaml_load

    raw = yaml_load(Path(path).read_text())
    if not isinstance(raw, dict):
        raise ConfigError([f"{path}: expected a mapping"])
    block = raw.pop("convergence", None) or {}
    if not isinstance(block, dict):
        raise ConfigError(["convergence: expected a mapping"])
    block = dict(block)
    rest = []
    for text in overrides or ():  # -s convergence.<key>=<value> sets a key of the study block
        if isinstance(text, str) and text.strip().startswith("convergence."):
            keys, value = parse_override(text)
            if len(keys) != 2:
                raise ConfigError([f"{'.'.join(keys)}: expected convergence.<key>=<value>"])
            block[keys[1]] = value
        else:
            rest.append(text)
    overrides = rest
    study = convergence_block(block, raw)
    cfg = config_from_dict(raw, overrides)
    if cfg.porosity is None:
        raise ConfigError(["porosity: the convergence study needs a porosity block (its Monte Carlo part)"])
    return cfg, study


def _det_task(args):
    cfg_yaml, cells, flow, rf, cfl, *shell = args
    from ..config import config_from_dict, yaml_load

    return deterministic_row(config_from_dict(yaml_load(cfg_yaml)), cells, flow, rf, cfl, *shell)


def mc_config(cfg, cells, flow, sigma, realizations):
    """The Monte Carlo variant of ``cfg``: one sigma, one chunk of ``realizations``, at ``cells`` cells."""
    from ..config import config_from_dict

    d = cfg.to_dict()
    d["grid"]["cells"] = int(cells)
    d["model"]["flow"] = flow
    d["porosity"]["sigma"] = [float(sigma)]
    d["monte_carlo"]["realizations"] = int(realizations)
    d["monte_carlo"]["chunk_size"] = int(realizations)
    d["output"]["fields"] = ["alpha_s", "T_ps"]
    d["output"]["dtype"] = "float32"
    # frames only at t_h/2, t_h, 3 t_h/2 ...: the probe needs the frame at t_h, the pooled statistics come
    # from the exact per-step accumulators, and every frame of a fine ensemble costs cells x realizations
    d["time"]["output_interval"] = 0.5 * float(cfg.analysis.probe.t)
    return config_from_dict(d)


def mc_row(cfg, cells, flow, sigma, realizations, threads=1):
    """P[T_ps > T_ig] of one ensemble at ``cells`` cells, and each realization's bed and front peaks.

    Beds: a physical bed (``porosity.field.grain_size``) is averaged over this grid's cells, the same bed on
    every grid (pipeline/run/fields.py); a per-cell field is sampled on the study's own grid (``cfg.grid.cells``)
    and injected piecewise-constant into the finer grids (physics.md 6.2). Either way every grid sees the
    same beds. Front-following probe (:func:`pipeline.products.front.front_peak`): each realization's peak
    T_ps of bed material within ``analysis.probe.front_window`` (whole cells) of its own front at t_h, the
    first cell from its first bed cell whose alpha_s falls below the ensemble's front level (the rule of the
    Monte Carlo products, :func:`pipeline.products.front.ensemble_front_level`: the midpoint between alpha_s0
    and the compacted value of the ensemble-mean profile), with a Wilson 95 % interval. Bed peak: the maximum
    over the bed of the exact T_ps_max accumulator (bed material, every step). Pooled: the products' pooled
    exceedance (:func:`pipeline.products.blocks.pooled_exceedance`, physics.md 6.4), mean over realizations
    with a bootstrap 95 % interval. Failed realizations are left out of every estimate and counted, and
    more than ``monte_carlo.max_failed_fraction`` of them raise NumericalFailure (physics.md 6.7). ``front_peak`` and ``bed_peak`` (realizations,) are NaN for a failed realization (and
    front_peak where no front is found).
    """
    from ..errors import check_failed_fraction
    from ..products import stats
    from ..products.blocks import pooled_exceedance
    from ..products.front import ensemble_front_level, front_peak, window_half_cells
    from ..run.parameters import output_times, probe_frame
    from ..run.simulate import run_batch, sample_fields

    c = mc_config(cfg, cells, flow, sigma, realizations)
    if cfg.porosity.field.grain_size is not None:
        alpha0, _ = sample_fields(c, 0, range(realizations))
    else:
        if cells % cfg.grid.cells:
            raise ValueError(f"convergence.mc_cells: {cells} is not a multiple of grid.cells = {cfg.grid.cells}")
        base = mc_config(cfg, cfg.grid.cells, flow, sigma, realizations)
        alpha0 = np.repeat(sample_fields(base, 0, range(realizations))[0], cells // cfg.grid.cells, axis=0)
    out = run_batch(c, alpha0, threads, labels=[f"0:{r}" for r in range(realizations)])
    ok = check_failed_fraction(out["status"], c.monte_carlo.max_failed_fraction,
                               f"realizations failed in the convergence study ({cells} cells, {flow}, sigma {sigma})")
    t = output_times(c)
    k_h = probe_frame(c, t)
    a_h, T_h, f_h = (out["frames"][q, k_h].T for q in range(3))  # (realization, x): alpha_s, T_ps, inflow_fraction
    a0 = c.porosity.mean
    half = window_half_cells(c.analysis.probe.front_window, c.dx)
    front_peak_ = np.full(realizations, np.nan)
    if ok.any():
        level = ensemble_front_level(a_h[ok].mean(axis=0), f_h[ok].mean(axis=0), a0)[2]
        for r in np.flatnonzero(ok):
            front_peak_[r] = front_peak(a_h[r], T_h[r], f_h[r], level, half)[1]
    bed_peak = np.where(ok, out["T_ps_max"].max(axis=0), np.nan)  # the accumulator counts bed material only
    T_ig = np.asarray(c.analysis.T_ig, float)
    peaks = front_peak_[np.isfinite(front_peak_)]
    n = peaks.size
    k = np.array([(peaks > thr).sum() for thr in T_ig])
    lo, hi = stats.wilson_interval(k, np.full_like(k, n))
    ta = np.transpose(out["time_above"], (2, 1, 0))[ok]  # (realization, x, T_ig), s
    frac = pooled_exceedance(ta, out["bed_time"].T[ok])  # (realization, T_ig)
    pooled = frac.mean(axis=0)
    plo, phi = np.array([stats.bootstrap_mean_interval(frac[:, q]) for q in range(T_ig.size)]).T
    # the shell model's P[runaway] over the realizations that did not fail (NaN under the closure)
    n_ok = int(ok.sum())
    k_run = int(np.isfinite(out["runaway_time"][ok]).sum())
    r_lo, r_hi = stats.wilson_interval(np.array([k_run]), np.array([n_ok]))
    shell = c.hotspot.model == "shell"
    return dict(P_front=k / max(n, 1), P_front_lo=lo, P_front_hi=hi, P_pooled=pooled, P_pooled_lo=plo,
                P_pooled_hi=phi, n_ok=n_ok, n_failed=int((~ok).sum()), T_ig=T_ig,
                wall_time=float(out["wall_time"]), front_peak=front_peak_, bed_peak=bed_peak,
                P_runaway=k_run / max(n_ok, 1) if shell else np.nan, P_runaway_lo=float(r_lo[0]) if shell else np.nan,
                P_runaway_hi=float(r_hi[0]) if shell else np.nan)


def pathwise_changes(g):
    """Pathwise changes of per-realization values ``g`` (grids, realizations) on grids refined by 2.

    For each pair (l-1, l) of successive grids, over the realizations finite on both: ``n``, ``mean``
    E[g_l - g_(l-1)], ``mean_abs`` E|g_l - g_(l-1)| with its standard error ``mean_abs_se``, ``var``
    Var(g_l - g_(l-1)) (ddof 1), ``mean_change`` the relative change of the ensemble mean
    (mean g_l - mean g_(l-1)) / mean g_l over those realizations; and the observed decay rates
    ``mean_abs_rate``, ``var_rate`` = log2 of the previous pair's value over this pair's (NaN for the first
    pair, or where a value is 0). Arrays of length grids - 1.
    """
    g = np.asarray(g, dtype=np.float64)
    n_pairs = g.shape[0] - 1
    out = {k: np.full(n_pairs, np.nan) for k in ("mean", "mean_abs", "mean_abs_se", "var", "mean_change",
                                                   "mean_abs_rate", "var_rate")}
    out["n"] = np.zeros(n_pairs, dtype=np.int64)
    for p in range(n_pairs):
        both = np.isfinite(g[p]) & np.isfinite(g[p + 1])
        d = g[p + 1, both] - g[p, both]
        out["n"][p] = d.size
        if d.size == 0:
            continue
        out["mean"][p] = d.mean()
        out["mean_abs"][p] = np.abs(d).mean()
        out["mean_change"][p] = d.mean() / g[p + 1, both].mean()
        if d.size > 1:
            out["mean_abs_se"][p] = np.abs(d).std(ddof=1) / math.sqrt(d.size)
            out["var"][p] = d.var(ddof=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in ("mean_abs", "var"):
            ratio = out[k][:-1] / out[k][1:]
            out[f"{k}_rate"][1:] = np.where((out[k][:-1] > 0) & (out[k][1:] > 0), np.log2(ratio), np.nan)
    return out


def paired_probability_change(g, T_ig):
    """P[g > T] on each grid (Wilson 95 %) and its pathwise change between successive grids.

    ``g`` (grids, realizations), NaN excluded. Per grid: ``P``, ``P_lo``, ``P_hi`` (grids, T). Per pair
    (l-1, l), over the realizations finite on both: ``change`` = P_l - P_(l-1), the mean of the paired
    indicator differences, with its percentile-bootstrap 95 % interval ``change_lo``, ``change_hi``, and
    ``within`` (int8): 1 where P_(l-1) lies inside the Wilson interval of P_l (pairs, T).
    """
    from ..products import stats

    g = np.asarray(g, dtype=np.float64)
    T = np.asarray(T_ig, dtype=np.float64)
    L = g.shape[0]
    out = {k: np.full((L, T.size), np.nan) for k in ("P", "P_lo", "P_hi")}
    for i in range(L):
        v = g[i][np.isfinite(g[i])]
        if v.size == 0:
            continue
        k = np.array([(v > t).sum() for t in T])
        out["P"][i] = k / v.size
        out["P_lo"][i], out["P_hi"][i] = stats.wilson_interval(k, np.full_like(k, v.size))
    for k in ("change", "change_lo", "change_hi"):
        out[k] = np.full((L - 1, T.size), np.nan)
    out["within"] = np.zeros((L - 1, T.size), dtype=np.int8)
    for p in range(L - 1):
        both = np.isfinite(g[p]) & np.isfinite(g[p + 1])
        for q, t in enumerate(T):
            d = (g[p + 1, both] > t).astype(float) - (g[p, both] > t).astype(float)
            if d.size:
                out["change"][p, q] = d.mean()
                out["change_lo"][p, q], out["change_hi"][p, q] = stats.bootstrap_mean_interval(d)
            out["within"][p, q] = int(out["P_lo"][p + 1, q] <= out["P"][p, q] <= out["P_hi"][p + 1, q])
    return out


def _mc_task(args):
    cfg_yaml, n, flow, sigma, realizations = args
    from ..config import config_from_dict, yaml_load

    return mc_row(config_from_dict(yaml_load(cfg_yaml)), n, flow, sigma, realizations)


def _map(func, args, jobs):
    """func over args, in ``jobs`` processes: the results in the order of args, each as soon as it is done."""
    from concurrent.futures import ProcessPoolExecutor

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            yield from ex.map(func, args)
    else:
        for a in args:
            yield func(a)


def _deterministic_part(cfg, study, text, jobs, say):
    """The deterministic variables (cells, flow, rate_factor), their coordinates, and the CFL check's number."""
    cells = list(study["cells"])
    rfs = [float(r) for r in study["rate_factors"]]
    tasks = []
    for n in cells:
        tasks.append((n, "kapila", 1.0, None))
        for rf in rfs:
            tasks.append((n, "finite_rate", rf, None))
    cfl_small = cfg.model.cfl * float(study["cfl_factor"])
    # the CFL check at the finest grid: F2 at the configured rate (rate factor 1), where the targets apply
    cfl_rates = [rf for rf in rfs if rf == 1.0]
    for rf in cfl_rates:
        tasks.append((cells[-1], "finite_rate", rf, cfl_small))
    tasks.sort(key=lambda tk: -tk[0])  # the long runs first
    results = {}
    for tk, m in zip(tasks, _map(_det_task, [(text, *tk) for tk in tasks], jobs)):
        results[tk] = m
        say(tk, m)
    names = ("excess", "E_hs", "front_speed", "front_speed_first", "front_speed_last", "front_width", "alpha_s1",
             "P1", "excess_x", "excess_t", "wall_time")
    units = dict(excess="K", E_hs="J kg-1", front_speed="m s-1", front_speed_first="m s-1",
                 front_speed_last="m s-1", front_width="m", alpha_s1="1", P1="Pa", excess_x="m", excess_t="s",
                 wall_time="s")
    long = dict(
        excess="peak T_ps - T_c over bed material > 1 mm from the piston face, t >= 4 us (output frames)",
        E_hs="hot-spot heat per unit solid mass behind the front at t_end (median)",
        front_speed="speed of the alpha_s mid-level crossing, least squares over the last half of the run",
        front_speed_first="front speed over the third quarter of the run",
        front_speed_last="front speed over the last quarter of the run",
        front_width="10-90 % width of the alpha_s front at t_end", alpha_s1="compacted alpha_s behind the front",
        P1="mixture stress behind the front", excess_x="position of the peak excess",
        excess_t="time of the peak excess", wall_time="wall time of the run")
    shape = (len(cells), len(CONVERGENCE_FLOWS), len(rfs))
    arr = {k: np.full(shape, np.nan) for k in names}
    for i, n in enumerate(cells):
        for j, flow in enumerate(CONVERGENCE_FLOWS):
            for q, rf in enumerate(rfs):
                m = results[(n, flow, 1.0 if flow == "kapila" else rf, None)]
                for k in names:
                    arr[k][i, j, q] = m[k]
    dims = ("cells", "flow", "rate_factor")
    data = {k: (dims, arr[k], {"units": units[k], "long_name": long[k]}) for k in names}
    order = np.full(shape, np.nan)
    rich = np.full(shape[1:], np.nan)
    fine = np.full(shape[1:], np.nan)
    cfl_change = np.full(shape[1:], np.nan)
    for j, flow in enumerate(CONVERGENCE_FLOWS):
        for q, rf in enumerate(rfs):
            f = arr["excess"][:, j, q]
            order[:, j, q] = observed_order(f)
            rich[j, q] = richardson(f, order[-1, j, q])
            fine[j, q] = (f[-1] - f[-2]) / f[-1] if f.size > 1 else np.nan
            key = (cells[-1], flow, rf, cfl_small)
            if key in results:
                cfl_change[j, q] = (results[key]["excess"] - f[-1]) / f[-1]
    data["excess_order"] = (dims, order, {"units": "1", "long_name": "observed order of the excess from the "
                                          "triple of grids ending at this one"})
    data["excess_richardson"] = (dims[1:], rich, {"units": "K", "long_name": "Richardson estimate of the "
                                                  "excess from the two finest grids (NaN where the order is "
                                                  "not positive)"})
    data["excess_change_finest"] = (dims[1:], fine, {"units": "1", "long_name": "relative change of the excess "
                                                     "between the two finest grids"})
    data["excess_change_half_cfl"] = (dims[1:], cfl_change, {
        "units": "1", "long_name": "relative change of the excess at the finest grid when the CFL number is "
                                   "multiplied by cfl_factor (F2 at the configured rate only; NaN elsewhere)"})
    coords = {"cells": ("cells", np.asarray(cells), {"units": "1", "long_name": "grid cells"}),
              "rate_factor": ("rate_factor", np.asarray(rfs), {"units": "1", "long_name": "F2 rate mu_acc / "
                                                               "model.compaction.mu_acc (F0 repeats its values)"})}
    return data, coords, cfl_small


def _shell_part(cfg, study, text, jobs, say):
    """The pore-shell variables (shell_velocity, shell_cells, shell_nodes) and their coordinates: F2 at the configured
    rate with hotspot.model: shell, on the uniform bed, at every grid of ``cells``, radial resolution of
    ``shell_nodes`` and piston velocity of ``shell_velocities`` (docs/hotspot_shell.md 8): the peak excess (as the
    deterministic part's), the first runaway, and the relative changes of the excess between the two finest
    grids and between the two finest radial resolutions (``shell_cells``: the grids, default ``cells``)."""
    cells = list(study["shell_cells"] or study["cells"])
    nodes = [int(n) for n in study["shell_nodes"]]
    vels = [float(v) for v in (study["shell_velocities"] or [cfg.boundary.left.velocity or 0.0])]
    tasks = [(v, n, k) for v in vels for n in cells for k in nodes]
    tasks.sort(key=lambda tk: -tk[1] * tk[2])  # the long runs first
    args = [(text, n, "finite_rate", 1.0, None, k, v) for (v, n, k) in tasks]
    results = {}
    for tk, m in zip(tasks, _map(_det_task, args, jobs)):
        results[tk] = m
        say(("shell", *tk), {key: m[key] for key in ("excess", "runaway_time", "wall_time")})
    shape = (len(vels), len(cells), len(nodes))
    names = {"excess": ("K", "peak T_ps - T_c of the pore-shell model over bed material > 1 mm from the piston face, "
                             "t >= 4 us (output frames)"),
             "runaway_time": ("s", "start time of the first step whose start state had run away (NaN: none before "
                                   "t_end; docs/hotspot_shell.md 4)"),
             "runaway_x": ("m", "cell centre of the first runaway (NaN: none)"),
             "wall_time": ("s", "wall time of the run")}
    arr = {k: np.full(shape, np.nan) for k in names}
    for a, v in enumerate(vels):
        for i, n in enumerate(cells):
            for q, k in enumerate(nodes):
                for key in names:
                    arr[key][a, i, q] = results[(v, n, k)][key]
    dims = ("shell_velocity", "shell_cells", "shell_nodes")
    data = {f"shell_{k}": (dims, arr[k], {"units": u, "long_name": ln}) for k, (u, ln) in names.items()}
    e = arr["excess"]
    grid_change = (e[:, -1, :] - e[:, -2, :]) / e[:, -1, :] if len(cells) > 1 else np.full((len(vels), len(nodes)), np.nan)
    node_change = (e[:, :, -1] - e[:, :, -2]) / e[:, :, -1] if len(nodes) > 1 else np.full((len(vels), len(cells)), np.nan)
    data["shell_excess_change_finest_grid"] = (("shell_velocity", "shell_nodes"), grid_change, {
        "units": "1", "long_name": "relative change of the shell model's excess between the two finest grids"})
    data["shell_excess_change_finest_nodes"] = (("shell_velocity", "shell_cells"), node_change, {
        "units": "1", "long_name": "relative change of the shell model's excess between the two finest radial "
                                   "resolutions"})
    coords = {"shell_cells": ("shell_cells", np.asarray(cells), {"units": "1", "long_name": "grid cells of the "
                                                                 "pore-shell runs"}),
              "shell_nodes": ("shell_nodes", np.asarray(nodes), {"units": "1", "long_name": "radial nodes of the pore "
                                                                 "shell (hotspot.shell.nodes)"}),
              "shell_velocity": ("shell_velocity", np.asarray(vels), {"units": "m s-1", "long_name": "piston velocity "
                                                                      "of the pore-shell runs"})}
    return data, coords


def _monte_carlo_part(cfg, study, text, jobs, say):
    """The Monte Carlo variables (mc_cells, flow, sigma, ...) with the pathwise comparison, and their coordinates."""
    mc_cells = list(study["mc_cells"])
    flows = list(study["mc_flows"])
    sig = [float(s) for s in study["mc_sigma"]]
    R = int(study["mc_realizations"])
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    mshape = (len(mc_cells), len(flows), len(sig), T_ig.size)
    mc = {k: np.full(mshape, np.nan) for k in ("P_front", "P_front_lo", "P_front_hi", "P_pooled", "P_pooled_lo",
                                                 "P_pooled_hi")}
    n_failed = np.zeros(mshape[:3], dtype=np.int64)
    mc_wall = np.full(mshape[:3], np.nan)
    runaway = {k: np.full(mshape[:3], np.nan) for k in ("P_runaway", "P_runaway_lo", "P_runaway_hi")}
    g = {q: np.full(mshape[:3] + (R,), np.nan) for q in QUANTITIES}
    mtasks = [(i, j, s, n, flow, sg) for i, n in enumerate(mc_cells) for j, flow in enumerate(flows)
              for s, sg in enumerate(sig)]
    margs = [(text, n, flow, sg, R) for (_, _, _, n, flow, sg) in mtasks]
    for (i, j, s, n, flow, sg), m in zip(mtasks, _map(_mc_task, margs, jobs)):
        say(("mc", n, flow, sg), {k: m[k] for k in ("P_front", "P_pooled", "n_failed", "wall_time")})
        for k in mc:
            mc[k][i, j, s] = m[k]
        n_failed[i, j, s] = m["n_failed"]
        mc_wall[i, j, s] = m["wall_time"]
        for k in runaway:
            runaway[k][i, j, s] = m[k]
        for q in QUANTITIES:
            g[q][i, j, s] = m[q]
    mdims = ("mc_cells", "flow", "sigma", "T_ig")
    mlong = dict(P_front="P[T_ps > T_ig] at the front-following probe (peak within analysis.probe.front_window "
                         "of each realization's own front at t_h)",
                 P_pooled="pooled space-time fraction of bed material with T_ps > T_ig (time-weighted, every step; "
                          "per realization sum_x time_above / sum_x bed_time)")
    data = {}
    for k, v in mc.items():
        base = k.split("_lo")[0].split("_hi")[0]
        ln = mlong[base] if k == base else f"95 % interval of {base}, {'lower' if k.endswith('_lo') else 'upper'}"
        data[k] = (mdims, v, {"units": "1", "long_name": ln})
    data["mc_failed"] = (mdims[:3], n_failed, {"units": "1", "long_name": "failed realizations"})
    data["mc_wall_time"] = (mdims[:3], mc_wall, {"units": "s", "long_name": "wall time of the ensemble"})
    if cfg.hotspot.model == "shell":
        for k, ln in (("P_runaway", "fraction of the realizations that did not fail whose pore shells ran away "
                                    "(docs/hotspot_shell.md 4)"),
                      ("P_runaway_lo", "95 % Wilson interval of P_runaway, lower"),
                      ("P_runaway_hi", "95 % Wilson interval of P_runaway, upper")):
            data[k] = (mdims[:3], runaway[k], {"units": "1", "long_name": ln})
    # pathwise: the same realizations on every grid
    qlong = {"bed_peak": "bed peak T_ps: max over the bed (bed material) and every step of T_ps",
             "front_peak": "front-following peak T_ps: max within analysis.probe.front_window of the realization's own "
                           "front at t_h"}
    rdims = ("mc_cells", "flow", "sigma", "realization")
    for q in QUANTITIES:
        data[f"mc_{q}"] = (rdims, g[q], {"units": "K", "long_name": f"{qlong[q]} (NaN: failed or no front)"})
    L, P = len(mc_cells), max(len(mc_cells) - 1, 0)
    pw = {k: np.full((len(QUANTITIES), P, len(flows), len(sig)), np.nan)
          for k in ("mean", "mean_abs", "mean_abs_se", "var", "mean_change", "mean_abs_rate", "var_rate")}
    pw_n = np.zeros((len(QUANTITIES), P, len(flows), len(sig)), dtype=np.int64)
    peak_mean = np.full((len(QUANTITIES), L, len(flows), len(sig)), np.nan)
    pp = {k: np.full((len(QUANTITIES), L, len(flows), len(sig), T_ig.size), np.nan) for k in ("P", "P_lo", "P_hi")}
    pc = {k: np.full((len(QUANTITIES), P, len(flows), len(sig), T_ig.size), np.nan)
          for k in ("change", "change_lo", "change_hi")}
    within = np.zeros((len(QUANTITIES), P, len(flows), len(sig), T_ig.size), dtype=np.int8)
    for a, q in enumerate(QUANTITIES):
        for j in range(len(flows)):
            for s in range(len(sig)):
                gq = g[q][:, j, s]
                with np.errstate(invalid="ignore"):
                    peak_mean[a, :, j, s] = [np.nanmean(row) if np.isfinite(row).any() else np.nan for row in gq]
                prob = paired_probability_change(gq, T_ig)
                for k in pp:
                    pp[k][a, :, j, s] = prob[k]
                if P:
                    ch = pathwise_changes(gq)
                    for k in pw:
                        pw[k][a, :, j, s] = ch[k]
                    pw_n[a, :, j, s] = ch["n"]
                    for k in pc:
                        pc[k][a, :, j, s] = prob[k]
                    within[a, :, j, s] = prob["within"]
    qdims = ("quantity", "mc_cells", "flow", "sigma")
    data["peak_mean"] = (qdims, peak_mean, {"units": "K", "long_name": "mean over the realizations of the quantity"})
    for k, ln in (("P", "P[quantity > T_ig] over the realizations"), ("P_lo", "95 % Wilson interval of P, lower"),
                  ("P_hi", "95 % Wilson interval of P, upper")):
        data[f"P_peak{k[1:]}"] = (qdims + ("T_ig",), pp[k], {"units": "1", "long_name": ln})
    pdims = ("quantity", "mc_pair", "flow", "sigma")
    meta = {"mean": ("K", "E[g_l - g_(l-1)], the same realizations on the pair's two grids"),
            "mean_abs": ("K", "E|g_l - g_(l-1)|, the same realizations on the pair's two grids"),
            "mean_abs_se": ("K", "standard error of E|g_l - g_(l-1)|"),
            "var": ("K2", "Var(g_l - g_(l-1)) (ddof 1)"),
            "mean_change": ("1", "relative change of the mean of g between the pair's grids, (mean g_l - mean "
                                 "g_(l-1)) / mean g_l"),
            "mean_abs_rate": ("1", "observed decay rate of E|g_l - g_(l-1)|: log2(previous pair / this pair)"),
            "var_rate": ("1", "observed decay rate of Var(g_l - g_(l-1)): log2(previous pair / this pair)")}
    if P:
        for k, (u, ln) in meta.items():
            data[f"pathwise_{k}"] = (pdims, pw[k], {"units": u, "long_name": ln})
        data["pathwise_n"] = (pdims, pw_n, {"units": "1", "long_name": "realizations finite on both grids of the pair"})
        for k, ln in (("change", "P_l - P_(l-1), paired (the same realizations)"),
                      ("change_lo", "95 % percentile-bootstrap interval of the paired change, lower"),
                      ("change_hi", "95 % percentile-bootstrap interval of the paired change, upper")):
            data[f"P_peak_{k}"] = (pdims + ("T_ig",), pc[k], {"units": "1", "long_name": ln})
        data["P_peak_change_within"] = (pdims + ("T_ig",), within, {
            "units": "1", "long_name": "P on the coarser grid of the pair lies inside the 95 % interval of P on the "
                                       "finer", "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "outside inside"})
    coords = {"mc_cells": ("mc_cells", np.asarray(mc_cells), {"units": "1", "long_name": "Monte Carlo grid cells"}),
              "mc_flow": flows,
              "sigma": ("sigma", np.asarray(sig), {"units": "1", "long_name": "std of alpha_s(x, 0)"}),
              "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold"}),
              "realization": ("realization", np.arange(R), {"standard_name": "realization", "units": "1",
                                                            "long_name": "realization index within its sigma"}),
              "quantity": ("quantity", np.asarray(QUANTITIES), {"long_name": "per-realization quantity g: "
                                                                "bed_peak = " + qlong["bed_peak"] + "; front_peak = "
                                                                + qlong["front_peak"]})}
    if P:
        coords["mc_pair"] = ("mc_pair", np.asarray(mc_cells[1:]), {
            "units": "1", "long_name": "pair of successive Monte Carlo grids, named by its finer grid's cells"})
    return data, coords


def run_study(cfg, study, jobs=1, log=None):
    """The whole study as an xarray Dataset (the ``convergence.nc`` product): the deterministic part (unless
    ``deterministic`` is false) and the Monte Carlo part with its pathwise comparison."""
    import xarray as xr

    from ..run.netcdf import global_attrs

    say = log or (lambda *a: None)
    text = cfg.to_yaml()
    data, coords, cfl_small = {}, {}, None
    if study["deterministic"]:
        data, coords, cfl_small = _deterministic_part(cfg, study, text, jobs, say)
    if study.get("shell_nodes"):
        sdata, scoords = _shell_part(cfg, study, text, jobs, say)
        data.update(sdata)
        coords.update(scoords)
    mdata, mcoords = _monte_carlo_part(cfg, study, text, jobs, say)
    data.update(mdata)
    det_flows = list(CONVERGENCE_FLOWS) if study["deterministic"] else []
    mc_flows = mcoords.pop("mc_flow")
    flows = det_flows + [f for f in mc_flows if f not in det_flows]
    coords.update(mcoords)
    coords["flow"] = ("flow", np.asarray(flows), {"long_name": "kapila = F0 (instantaneous relaxation), "
                                                  "finite_rate = F2"})
    ds = xr.Dataset({k: v for k, v in data.items() if "flow" not in v[0]}, coords=coords,
                    attrs=global_attrs(cfg, "hotspots mesh-convergence study"))
    # the Monte Carlo variables are on the mc_flows, the deterministic ones on CONVERGENCE_FLOWS: align on the union
    for k, v in data.items():
        if "flow" in v[0]:
            part_flows = mc_flows if k in mdata else det_flows
            ds[k] = xr.DataArray(v[1], dims=v[0], coords={"flow": np.asarray(part_flows)}, attrs=v[2]).reindex(
                flow=np.asarray(flows), fill_value=_fill(v[1]))
    if cfl_small is not None:
        ds.attrs["cfl_check"] = float(cfl_small)
    ds.attrs["mc_realizations"] = int(study["mc_realizations"])
    ds.attrs["front_window_m"] = float(cfg.analysis.probe.front_window)
    ds.attrs["deterministic_bed"] = ("uniform alpha_s = porosity.mean (porosity: null)" if study["deterministic"]
                                     else "none (deterministic part not run)")
    ds.attrs["mc_beds"] = ("the same beds on every grid: cell averages of physical beds (porosity.field.grain_size)"
                           if cfg.porosity.field.grain_size is not None else
                           "the same beds on every grid: per-cell fields drawn on the grid.cells grid and injected "
                           "piecewise-constant into the finer grids")
    return ds


def _fill(a):
    """The fill value of a variable reindexed onto flows it was not run for."""
    return -1 if np.asarray(a).dtype.kind in "iu" else np.nan


def convergence_figure(ds, path):
    """Three panels: the peak excess against cells (F0 and F2 at each rate factor), the front speed
    against cells with the reference speeds, and P[T_ps > T_ig] (front-following probe, lowest threshold)
    against the Monte Carlo grid, with 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..figures.footer import draw_footer, footer_text

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    n = ds.cells.values
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax[0].plot(n, ds.excess.sel(flow="kapila").isel(rate_factor=0), "k-o", label="F0 (Kapila limit)")
    for q, rf in enumerate(ds.rate_factor.values):
        ax[0].plot(n, ds.excess.sel(flow="finite_rate").isel(rate_factor=q), "-s", color=colors[q],
                   label=f"F2, rate x {rf:.3g}")
        ax[1].plot(n, ds.front_speed.sel(flow="finite_rate").isel(rate_factor=q), "-s", color=colors[q],
                   label=f"F2, rate x {rf:.3g}")
    ax[1].plot(n, ds.front_speed.sel(flow="kapila").isel(rate_factor=0), "k-o", label="F0")
    for v, lab in ((304.5, "resolved jump 304.5"), (341.8, "F0 relaxation route 341.8"),
                   (358.0, "phase Hugoniot 358.0")):
        ax[1].axhline(v, color="0.5", ls=":", lw=1)
        ax[1].text(n[0], v, lab, fontsize=7, va="bottom", color="0.3")
    for a in ax[:2]:
        a.set_xscale("log", base=2)
        a.set_xticks(n, [str(v) for v in n])
        a.minorticks_off()
        a.set_xlabel("cells (1.6 cm bed)")
        a.legend(fontsize=7)
    ax[0].set_ylabel("peak T_ps - T_c over bed material (K)")
    ax[0].set_title("hot-spot excess, uniform bed")
    ax[1].set_ylabel("front speed (m/s)")
    ax[1].set_title("compaction front speed")
    m = ds.mc_cells.values
    thr = float(ds.T_ig.values[0])
    k = 0
    for j, flow in enumerate(ds.flow.values):
        for s, sg in enumerate(ds.sigma.values):
            sel = dict(flow=flow, sigma=sg, T_ig=thr)
            y = ds.P_front.sel(**sel).values
            lo = ds.P_front_lo.sel(**sel).values
            hi = ds.P_front_hi.sel(**sel).values
            ax[2].errorbar(m * (1 + 0.03 * k), y, yerr=[y - lo, hi - y], marker="o" if flow == "kapila" else "s",
                           ls="-", capsize=3, label=f"{'F0' if flow == 'kapila' else 'F2'}, sigma = {sg:g}")
            k += 1
    ax[2].set_xscale("log", base=2)
    ax[2].set_xticks(m, [str(v) for v in m])
    ax[2].minorticks_off()
    ax[2].set_xlabel("cells (beds sampled on the coarsest grid)")
    ax[2].set_ylabel(f"P[T_ps > {thr:g} K], front-following probe")
    ax[2].set_title(f"exceedance ({int(ds.attrs.get('mc_realizations', 0))} realizations, 95 % Wilson)")
    ax[2].set_ylim(-0.02, 1.02)
    ax[2].legend(fontsize=7)
    fig.suptitle(f"mesh convergence, preset {ds.attrs.get('preset', '?')}", fontsize=10)
    draw_footer(fig, footer_text(ds.attrs))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def shell_figure(ds, path):
    """The pore-shell part (docs/hotspot_shell.md 8): its peak excess against cells, one line per radial
    resolution, at each piston velocity without a runaway, and the first runaway time against cells at each
    velocity with one; a figure saying so where the study has no pore-shell part."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..figures.footer import draw_footer, footer_text

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    if "shell_excess" not in ds:
        for a in ax:
            a.set_axis_off()
        ax[0].text(0.5, 0.5, "no pore-shell part in this study (convergence.shell_nodes: null)", ha="center",
                   transform=ax[0].transAxes)
    else:
        n = ds.shell_cells.values
        for v in ds.shell_velocity.values:
            t = ds.shell_runaway_time.sel(shell_velocity=v)
            for q, k in enumerate(ds.shell_nodes.values):
                if np.isfinite(t.sel(shell_nodes=k).values).any():
                    ax[1].plot(n, 1e6 * t.sel(shell_nodes=k).values, "-s", label=f"{v:g} m/s, {k} nodes")
                else:
                    ax[0].plot(n, ds.shell_excess.sel(shell_velocity=v, shell_nodes=k).values, "-o",
                               label=f"{v:g} m/s, {k} nodes")
        for a in ax:
            a.set_xscale("log", base=2)
            a.set_xticks(n, [str(c) for c in n])
            a.minorticks_off()
            a.set_xlabel("cells (1.6 cm bed)")
            if a.lines:
                a.legend(fontsize=7)
            else:
                a.text(0.5, 0.5, "no run in this class", ha="center", transform=a.transAxes)
        ax[0].set_ylabel("peak T_ps - T_c over bed material (K)")
        ax[0].set_title("pore-shell excess, runs without a runaway")
        ax[1].set_ylabel("first runaway time (us)")
        ax[1].set_title("pore-shell runaway, runs with one")
    fig.suptitle(f"pore-shell model: grid and radial convergence, preset {ds.attrs.get('preset', '?')}", fontsize=10)
    draw_footer(fig, footer_text(ds.attrs))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pathwise_figure(ds, path):
    """The pathwise comparison of the Monte Carlo part: E|g_l - g_(l-1)| and Var(g_l - g_(l-1)) against the
    pair's finer grid (log-log), the mean of g per grid, and P[g > T_ig] per grid with 95 % intervals for the
    bed peak and the front-following peak; one line per flow, sigma and quantity (or threshold)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..figures.footer import draw_footer, footer_text

    fig, ax = plt.subplots(2, 3, figsize=(15, 8.4))
    ax = ax.ravel()
    m = ds.mc_cells.values
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ["-", "--", ":", "-."]
    flows = [f for f in ds.flow.values if np.isfinite(ds.mc_bed_peak.sel(flow=f).values).any()]
    label = {"kapila": "F0", "finite_rate": "F2"}
    has_pairs = "mc_pair" in ds.dims
    k = 0
    for flow in flows:
        for s, sg in enumerate(ds.sigma.values):
            for a, q in enumerate(ds.quantity.values):
                sel = dict(flow=flow, sigma=sg, quantity=q)
                tag = f"{label[flow]}, sigma = {sg:g}, {q}"
                c, st = colors[k % len(colors)], styles[a % len(styles)]
                if has_pairs:
                    p = ds.mc_pair.values
                    y = ds.pathwise_mean_abs.sel(**sel).values
                    se = ds.pathwise_mean_abs_se.sel(**sel).values
                    ax[0].errorbar(p, y, yerr=se, ls=st, marker="o", color=c, capsize=3, label=tag)
                    ax[1].plot(p, ds.pathwise_var.sel(**sel).values, ls=st, marker="o", color=c, label=tag)
                ax[2].plot(m, ds.peak_mean.sel(**sel).values, ls=st, marker="o", color=c, label=tag)
            k += 1
    for i, q in enumerate(ds.quantity.values):
        a_ = ax[3 + i]
        kk = 0
        for flow in flows:
            for s, sg in enumerate(ds.sigma.values):
                for t, thr in enumerate(ds.T_ig.values):
                    sel = dict(flow=flow, sigma=sg, quantity=q, T_ig=thr)
                    y, lo, hi = (ds[v].sel(**sel).values for v in ("P_peak", "P_peak_lo", "P_peak_hi"))
                    a_.errorbar(m * (1 + 0.02 * t), y, yerr=[y - lo, hi - y], ls=styles[kk % len(styles)],
                                marker="o", color=colors[t % len(colors)], capsize=2,
                                label=f"{label[flow]}, sigma = {sg:g}, T = {thr:g} K")
                kk += 1
        a_.set_ylim(-0.02, 1.02)
        a_.set_ylabel(f"P[{q} > T]")
        a_.set_title(f"P[{q} > T] per grid (95 % Wilson)")
    for a_ in ax[:5]:
        a_.set_xscale("log", base=2)
        a_.set_xticks(m, [str(v) for v in m])
        a_.minorticks_off()
        a_.legend(fontsize=6)
    for a_ in ax[:2]:
        a_.set_yscale("log")
        a_.set_xlabel("finer grid of the pair (cells)")
    for a_ in ax[2:5]:
        a_.set_xlabel("cells")
    ax[0].set_ylabel("E|g_l - g_(l-1)| (K)")
    ax[0].set_title("mean absolute pathwise change (+- 1 SE)")
    ax[1].set_ylabel("Var(g_l - g_(l-1)) (K^2)")
    ax[1].set_title("variance of the pathwise change")
    ax[2].set_ylabel("mean of g (K)")
    ax[2].set_title("ensemble mean of g")
    import textwrap

    ax[5].axis("off")
    note = [f"{int(ds.attrs.get('mc_realizations', 0))} realizations per sigma, the same on every grid",
            str(ds.attrs.get("mc_beds", "")), f"bed: {ds.attrs.get('porosity_bed', '')}"]
    ax[5].text(0, 1, "\n".join(textwrap.fill(t, 60) for t in note), va="top", fontsize=7, transform=ax[5].transAxes)
    fig.suptitle(f"pathwise convergence, preset {ds.attrs.get('preset', '?')}, study {ds.attrs.get('study', '?')}",
                 fontsize=10)
    draw_footer(fig, footer_text(ds.attrs))
    fig.savefig(path, dpi=120)
    plt.close(fig)
