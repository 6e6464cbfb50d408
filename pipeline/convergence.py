"""Mesh-convergence study of the hot-spot excess (issue 11; docs/finite_rate.md).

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
- ``P1``: the mixture stress behind the front (same median).

The observed order from three successive grids (ratio 2) is p = log2((f1 - f2)/(f2 - f3)), the Richardson
estimate f3 + (f3 - f2)/(2^p - 1) (meaningful where p > 0 and the differences have one sign).
"""
from __future__ import annotations

import math

import numpy as np


def crossing(x, profile, level):
    """Right-most position where ``profile`` crosses ``level``, linearly interpolated between cells."""
    above = (profile - level) > 0
    idx = np.where(above[:-1] != above[1:])[0]
    if idx.size == 0:
        return math.nan
    i = idx.max()
    f = (level - profile[i]) / (profile[i + 1] - profile[i])
    return float(x[i] + f * (x[i + 1] - x[i]))


def _speed(t, pos):
    ok = np.isfinite(pos)
    if ok.sum() < 3:
        return math.nan
    return float(np.polyfit(t[ok], pos[ok], 1)[0])


def run_metrics(ds, alpha_s0, v_p, margin=1.0e-3, t_min=4.0e-6):
    """The metrics of the module docstring from one deterministic dataset with fields alpha_s, p, T_ps,
    T_c and E_hs (dims x, t)."""
    x = ds.x.values
    t = ds.t.values
    a = ds.alpha_s.transpose("x", "t").values
    t_end = t[-1]
    x_b = v_p * t_end + margin
    bed = x > x_b
    a_end = a[:, -1]
    a_max = float(np.nanmax(a_end[bed]))
    x_mid = crossing(x, a_end, alpha_s0 + 0.5 * (a_max - alpha_s0))
    behind = bed & (x < x_b + 0.5 * (x_mid - x_b))
    if not behind.any():
        behind = bed & (x < x_mid)
    alpha_s1 = float(np.median(a_end[behind]))
    lev = lambda f: alpha_s0 + f * (alpha_s1 - alpha_s0)  # noqa: E731
    x10 = crossing(x, a_end, lev(0.1))
    x90 = crossing(x, a_end, lev(0.9))
    sel = t >= 0.5 * t_end
    pos = np.array([crossing(x, a[:, k], lev(0.5)) for k in range(t.size)])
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


def deterministic_config(cfg, cells, flow, rate_factor, cfl=None):
    """The uniform-bed (porosity: null) deterministic variant of ``cfg`` at ``cells`` cells, ``flow`` and
    mu_acc times ``rate_factor`` (F2), with the fields the metrics need."""
    from .config import config_from_dict

    d = cfg.to_dict()
    d["porosity"] = None
    d["grid"]["cells"] = int(cells)
    d["model"]["flow"] = flow
    d["model"]["compaction"]["mu_acc"] = float(cfg.model.mu_acc) * float(rate_factor)
    if cfg.model.tau:
        d["model"]["compaction"]["tau"] = float(cfg.model.tau) / float(rate_factor)
    if cfl is not None:
        d["model"]["cfl"] = float(cfl)
    d["output"]["fields"] = ["alpha_s", "p", "T_ps", "T_c", "E_hs"]
    d["output"]["dtype"] = "float64"
    return config_from_dict(d)


def deterministic_row(cfg, cells, flow, rate_factor, cfl=None):
    """Metrics (run_metrics) and wall time of one deterministic run."""
    import time

    from .simulate import deterministic_dataset

    c = deterministic_config(cfg, cells, flow, rate_factor, cfl)
    t0 = time.perf_counter()
    ds = deterministic_dataset(c)
    m = run_metrics(ds, c.initial.alpha_s, float(c.boundary.left.velocity or 0.0))
    m["wall_time"] = time.perf_counter() - t0
    return m
