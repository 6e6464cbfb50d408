"""The blocks of product variables that several products share (physics.md 6.4, design.md 5), each a dict
``name -> (dims, values, attrs)`` for ``xr.Dataset``:

- :func:`kde_block`: a probe's empirical exceedance with Wilson intervals and its KDE PDF/CDF;
- :func:`residence_block`: reflected KDE, quantiles and count of the positive residence times;
- :func:`mean_interval`: an ensemble mean over realizations with its bootstrap interval and heavy-tail
  diagnostics;
- :func:`event_block`: the fraction of realizations with an event (thermal runaway) and its Wilson interval;
- :func:`event_distribution_block`: quantiles and KDE of a per-realization quantity of the events (runaway time,
  depth);

and the per-realization scalars computed from the solver's exact accumulators that several products use
(:func:`pooled_exceedance`, :func:`rate_integral`, :func:`residence_time`).
"""
from __future__ import annotations

import numpy as np

from . import stats
from ..run.netcdf import BED_RULE

BED = f"{BED_RULE} (bed material; material injected through the piston face excluded)"
FRAME_NOTE = ("sampled at the saved frames (time.output_interval; linear interpolation in time between the two "
              "time steps around each output time), not a time average")
QUANTILES = np.array([0.5, 0.9, 0.99])


def kde_block(samples, prefix, T_ig):
    """Exceedance (empirical + Wilson, and from the KDE) and KDE PDF/CDF of one probe's samples (NaN: the
    realization holds no bed material there, or has no front), the KDE points as the coordinate
    ``<prefix>_T_grid`` of the PDF and CDF."""
    grid_dim = f"{prefix}_T_grid"
    x = np.asarray(samples, float)
    x = x[np.isfinite(x)]
    n = x.size
    label = {"probe": "fixed-point probe", "front": "front-following probe"}[prefix]
    k = np.array([(x > T).sum() for T in T_ig])
    lo, hi = stats.wilson_interval(k, np.full_like(k, n))
    grid = stats.kde_grid(x, 100)
    h = stats.ksdensity_bandwidth(x) if n else np.nan
    pdf, cdf = stats.kde_pdf_cdf(x, grid, h) if n else (np.full(100, np.nan),) * 2
    if n and h > 0:
        _, cdf_T = stats.kde_pdf_cdf(x, np.asarray(T_ig, float), h)
    else:
        cdf_T = np.full(len(T_ig), np.nan)
    return {
        f"{prefix}_exceedance": (("T_ig",), k / n if n else np.full(len(T_ig), np.nan), {"units": "1", "long_name": f"{label}: fraction of realizations with T_ps > T_ig", "ancillary_variables": f"{prefix}_exceedance_lo {prefix}_exceedance_hi", "comment": "bed material only; " + FRAME_NOTE}),
        f"{prefix}_exceedance_lo": (("T_ig",), lo, {"units": "1", "long_name": f"{label}: Wilson 95 % interval of {prefix}_exceedance, lower"}),
        f"{prefix}_exceedance_hi": (("T_ig",), hi, {"units": "1", "long_name": f"{label}: Wilson 95 % interval of {prefix}_exceedance, upper"}),
        f"{prefix}_kde_exceedance": (("T_ig",), 1.0 - cdf_T, {"units": "1", "long_name": f"{label}: 1 - F_KDE(T_ig)"}),
        f"{prefix}_T_grid": ((grid_dim,), grid, {"units": "K", "long_name": f"{label}: KDE evaluation points"}),
        f"{prefix}_pdf": ((grid_dim,), pdf, {"units": "K-1", "long_name": f"{label}: KDE density of T_ps"}),
        f"{prefix}_cdf": ((grid_dim,), cdf, {"units": "1", "long_name": f"{label}: KDE CDF of T_ps"}),
        f"{prefix}_bandwidth": ((), h, {"units": "K", "long_name": "KDE bandwidth (MATLAB ksdensity rule)"}),
        f"{prefix}_n": ((), n, {"units": "1", "long_name": "number of samples"}),
    }


def residence_block(values, name, T_ig):
    """Reflected KDE PDF/CDF, quantiles and count of the positive residence times, per threshold."""
    pdf = np.full((len(T_ig), 100), np.nan)
    cdf = np.full_like(pdf, np.nan)
    grid = np.full_like(pdf, np.nan)
    quant = np.full((len(T_ig), QUANTILES.size), np.nan)
    count = np.zeros(len(T_ig), dtype=np.int64)
    for j in range(len(T_ig)):
        v = values[..., j].ravel()
        v = v[v > 0]
        count[j] = v.size
        if v.size:
            grid[j] = stats.kde_grid(v, 100, positive=True)
            pdf[j], cdf[j] = stats.reflected_kde_pdf_cdf(v, grid[j])
            quant[j] = np.quantile(v, QUANTILES)
    what = "total" if name.startswith("time_above") else "longest contiguous"
    if name.endswith(MATERIAL_SUFFIX):
        what += " (material frame: along the solid's path)"
    return {
        f"{name}_grid": (("T_ig", "tau_point"), grid, {"units": "s", "long_name": f"{what} time above T_ig: KDE points"}),
        f"{name}_pdf": (("T_ig", "tau_point"), pdf, {"units": "s-1", "long_name": f"{what} time above T_ig (> 0): reflected KDE density"}),
        f"{name}_cdf": (("T_ig", "tau_point"), cdf, {"units": "1", "long_name": f"{what} time above T_ig (> 0): reflected KDE CDF"}),
        f"{name}_quantile": (("T_ig", "quantile"), quant, {"units": "s", "long_name": f"quantiles of the {what} time above T_ig (> 0)"}),
        f"{name}_n": (("T_ig",), count, {"units": "1", "long_name": f"number of (cell, realization) pairs with {what} time above > 0"}),
    }


#: the suffix of the products of the material-frame accumulators (physics.md 6.8)
MATERIAL_SUFFIX = "_material"
#: least number of events for a KDE of their distribution (a bandwidth needs a spread)
KDE_MIN_EVENTS = 2


def event_block(flags, name, what):
    """``P_<name>``: the fraction of the realizations whose ``flags`` (n,) are set (1) with its Wilson 95 %
    interval (stats.wilson_interval), and ``n_<name>`` the count; NaN for no realizations."""
    f = np.asarray(flags)
    n = int(f.size)
    k = int((f == 1).sum())
    lo, hi = stats.wilson_interval(k, n)
    p = k / n if n else np.nan
    return {
        f"P_{name}": ((), p, {"units": "1", "long_name": f"fraction of the realizations that did not fail in which {what}",
                              "ancillary_variables": f"P_{name}_lo P_{name}_hi n_{name}",
                              "comment": "k/n over the realizations that did not fail (failed ones excluded and "
                                         "counted in n_failed, physics.md 6.7)"}),
        f"P_{name}_lo": ((), lo, {"units": "1", "long_name": f"Wilson 95 % interval of P_{name}, lower"}),
        f"P_{name}_hi": ((), hi, {"units": "1", "long_name": f"Wilson 95 % interval of P_{name}, upper"}),
        f"n_{name}": ((), k, {"units": "1", "long_name": f"number of realizations in which {what}"}),
    }


def event_distribution_block(values, name, units, what, points=100):
    """The distribution of a quantity of the events, ``values`` (n,) per realization (NaN: no event there):
    ``<name>_quantile`` (QUANTILES), ``<name>_n`` and, with at least :data:`KDE_MIN_EVENTS` events, the KDE
    ``<name>_pdf`` / ``_cdf`` on the points ``<name>_grid`` (dimension ``<name>_point``), reflected at 0
    (stats.reflected_kde_pdf_cdf) when every value is >= 0, else the plain Gaussian KDE (stats.kde_pdf_cdf), with
    the ksdensity bandwidth ``<name>_bandwidth``; NaN where there are fewer events."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    n = v.size
    grid = pdf = cdf = np.full(points, np.nan)
    h = np.nan
    method = f"fewer than {KDE_MIN_EVENTS} events: no KDE"
    if n >= KDE_MIN_EVENTS:
        positive = bool((v >= 0).all())
        h = stats.ksdensity_bandwidth(v)
        grid = stats.kde_grid(v, points, positive=positive)
        pdf, cdf = (stats.reflected_kde_pdf_cdf if positive else stats.kde_pdf_cdf)(v, grid)
        method = ("Gaussian KDE reflected at 0" if positive else "Gaussian KDE") + \
            ", h = MAD/0.6745 (4/(3N))^(1/5) (MATLAB ksdensity default)"
    quant = np.quantile(v, QUANTILES) if n else np.full(QUANTILES.size, np.nan)
    dim = (f"{name}_point",)
    inv = f"{units}-1" if units != "1" else "1"
    return {
        f"{name}_quantile": (("quantile",), quant, {"units": units, "long_name": f"quantiles of {what} over the events"}),
        f"{name}_n": ((), n, {"units": "1", "long_name": f"number of events with a {what}"}),
        f"{name}_grid": (dim, grid, {"units": units, "long_name": f"{what}: KDE points"}),
        f"{name}_pdf": (dim, pdf, {"units": inv, "long_name": f"{what}: KDE density over the events", "comment": method}),
        f"{name}_cdf": (dim, cdf, {"units": "1", "long_name": f"{what}: KDE CDF over the events", "comment": method}),
        f"{name}_bandwidth": ((), h, {"units": units, "long_name": f"{what}: KDE bandwidth (MATLAB ksdensity rule)"}),
    }


def mean_interval(per_realization, name, units, long_name, comment=""):
    """Ensemble mean over realizations (equal weights) of per-realization values (n,) or (n, T_ig), with

    - ``_lo``/``_hi``: percentile-bootstrap 95 % interval of the mean (stats.bootstrap_mean_interval);
    - ``_max_share``: largest value / sum of values (stats.max_share);
    - ``_tail_index``: Hill estimate from the top 10 % (stats.hill_tail_index);
    - ``_interval_reliable``: 1 where the tail index is >= stats.TAIL_INDEX_RELIABLE, else 0 (the measured
      coverage of the bootstrap interval is then well below 95 %: 0.72-0.78 at tail index 1.5, n = 600);
    - ``_quantile``: median, 90 % and 99 % quantiles of the per-realization values (stable under heavy
      tails).
    """
    v = np.asarray(per_realization, float)
    cols = v[:, None] if v.ndim == 1 else v
    est = np.array([c.mean() if c.size else np.nan for c in cols.T])
    lo, hi = np.array([stats.bootstrap_mean_interval(c) for c in cols.T]).T
    share = np.array([stats.max_share(c) if (c >= 0).all() else np.nan for c in cols.T])
    tail = np.array([stats.hill_tail_index(c) for c in cols.T])
    reliable = (np.nan_to_num(tail, nan=-1.0) >= stats.TAIL_INDEX_RELIABLE).astype(np.int8)
    quant = np.array([np.quantile(c, QUANTILES) if c.size else np.full(QUANTILES.size, np.nan) for c in cols.T])
    dims = () if v.ndim == 1 else ("T_ig",)
    shape = (lambda a: a[0]) if v.ndim == 1 else (lambda a: a)
    anc = " ".join(f"{name}_{s}" for s in ("lo", "hi", "max_share", "tail_index", "interval_reliable"))
    return {
        name: (dims, shape(est), {"units": units, "long_name": long_name, "cell_methods": "realization: mean",
                                  "ancillary_variables": anc, "comment": comment}),
        f"{name}_lo": (dims, shape(lo), {"units": units, "long_name": f"percentile-bootstrap 95 % interval of {name} over realizations, lower"}),
        f"{name}_hi": (dims, shape(hi), {"units": units, "long_name": f"percentile-bootstrap 95 % interval of {name} over realizations, upper"}),
        f"{name}_max_share": (dims, shape(share), {"units": "1", "long_name": f"{name}: share of the sum over realizations carried by the largest one"}),
        f"{name}_tail_index": (dims, shape(tail), {"units": "1", "long_name": f"{name}: Hill tail index of the per-realization values (top {stats.HILL_FRACTION:.0%})",
                                                   "comment": "NaN: fewer than 10 % of the realizations are positive; inf: no tail"}),
        f"{name}_interval_reliable": (dims, shape(reliable), {"units": "1", "long_name": f"{name}: 1 if its bootstrap interval is reliable",
                                                               "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "not_reliable reliable",
                                                               "comment": f"0 where the tail index is below {stats.TAIL_INDEX_RELIABLE:g} or not estimated: "
                                                                          "the measured coverage of the 95 % percentile-bootstrap interval of the mean of Pareto samples "
                                                                          "(n = 600) is 0.72-0.78 at tail index 1.5 and 0.90-0.93 at 3"}),
        f"{name}_quantile": (dims + ("quantile",), quant if v.ndim == 2 else quant[0], {"units": units, "long_name": f"quantiles of the per-realization values of {name}"}),
    }



def pooled_exceedance(time_above, bed_time):
    """Per realization, the pooled space-time fraction of bed material with T_ps > T_ig (physics.md 6.4):
    sum_x time_above / sum_x bed_time, time-weighted over every step.  ``time_above`` (realization, x,
    T_ig) and ``bed_time`` (realization, x), both s, are the solver's exact accumulators, which count a
    step only where the cell holds bed material at its end; returns (realization, T_ig), 1."""
    time_above = np.asarray(time_above, dtype=np.float64)
    bed_time = np.asarray(bed_time, dtype=np.float64)
    return time_above.sum(axis=1) / bed_time.sum(axis=1)[:, None]


def rate_integral(rate_time_integral, dx, axis=-1):
    """Per realization, the integral of the reaction rate over time and over the bed length (m):
    sum over the cells (``axis``) of dx times the exact per-step time integral of the rate in the cell (the solver
    accumulator rate_time_integral, which counts bed material only).  Each realization's cells are summed as one
    contiguous row (numpy's pairwise sum), so its bits do not depend on the other realizations of the array or on
    its layout."""
    rows = np.ascontiguousarray(np.moveaxis(np.asarray(rate_time_integral), axis, -1))
    return rows.sum(axis=-1) * dx


def residence_time(longest_above, axis=-2):
    """Per realization and threshold, the longest contiguous time (s) that any bed cell spent with T_ps > T_ig:
    the maximum over the cells (``axis``) of the exact per-step accumulator longest_above (bed material only)."""
    return np.asarray(longest_above).max(axis=axis)
