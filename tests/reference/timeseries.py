"""Reference reductions of sampled values: exceedance fractions and residence times (physics.md 6.4, 9.11).

Plain numpy, independent of ``solver/`` and ``pipeline/`` (neither imports this module), so a test that
compares production code with these functions compares two separate implementations of one rule:

- :func:`exceedance_fraction`, the empirical P[T > T_ig] of a set of values, pointwise or pooled: the
  reference for the convergence study's front-following P_front, counted from the per-realization peaks
  the product stores (pipeline/studies/convergence.py, tests/test_convergence_study.py);
- :func:`residence_time` (total time above a threshold) and :func:`longest_time_above` (the longest
  contiguous interval above it, the paper's tau = t2 - t1) of a sampled time series: the references for the
  solver's exact per-step accumulators ``time_above`` and ``longest_above``
  (``solver.integrate.accumulate_residence``, tests/test_accumulators.py).

NaN values never count as above a threshold.
"""
from __future__ import annotations

import numpy as np

__all__ = ["exceedance_fraction", "residence_time", "longest_time_above"]


def exceedance_fraction(values, threshold: float, axis=None):
    """Fraction of values strictly greater than ``threshold``, ignoring NaN.

    This is the empirical P[T > T_ig], pointwise or pooled over (x, t, realization) (physics.md 6.4).

    Parameters
    ----------
    values : array_like
        Values, any shape. NaN (failed realizations) is neither counted as exceeding nor in the total.
    threshold : float
        Threshold.
    axis : int or tuple of int, optional
        Axes to reduce; default all (pooled fraction).

    Returns
    -------
    float or numpy.ndarray
        The fraction; NaN where there are no non-NaN values.
    """
    v = np.asarray(values, dtype=np.float64)
    valid = ~np.isnan(v)
    count = np.sum(v > threshold, axis=axis)
    total = np.sum(valid, axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(total > 0, count / np.maximum(total, 1), np.nan)
    return float(frac) if np.ndim(frac) == 0 else frac


def _time_weights(values: np.ndarray, dt) -> np.ndarray:
    """Broadcast ``dt`` (scalar or per-step) against ``values`` whose time axis is last."""
    dt_arr = np.asarray(dt, dtype=np.float64)
    if np.any(dt_arr < 0) or not np.all(np.isfinite(dt_arr)):
        raise ValueError("dt must be finite and non-negative")
    try:
        return np.broadcast_to(dt_arr, values.shape)
    except ValueError:
        raise ValueError(
            f"dt of shape {dt_arr.shape} does not broadcast against values of shape {values.shape} "
            "(time axis last)"
        ) from None


def residence_time(values, dt, threshold: float, axis: int = -1):
    """Total time above ``threshold``: tau = sum_n dt_n 1[T_n > threshold] (physics.md 6.4).

    A reference reduction of a sampled time series (the solver accumulates the same sum exactly, per
    step); it counts every excursion, so it equals the duration of the excursion only for a single
    maximum (``mc_read_timecorr.m``). NaN values never count as above.

    Parameters
    ----------
    values : array_like
        Time series, time along ``axis``.
    dt : float or array_like
        Step(s) associated with each sample: a scalar, a 1-D array with one entry per step, or an array
        broadcastable against ``values`` (time last after moving ``axis``).
    threshold : float
        Threshold (e.g. T_ig = 650 K).
    axis : int, optional
        Time axis.

    Returns
    -------
    float or numpy.ndarray
        Residence time(s), shape of ``values`` without ``axis``.
    """
    v = np.moveaxis(np.asarray(values, dtype=np.float64), axis, -1)
    w = _time_weights(v, dt)
    tau = np.sum(np.where(v > threshold, w, 0.0), axis=-1)
    return float(tau) if np.ndim(tau) == 0 else tau


def longest_time_above(values, dt, threshold: float, axis: int = -1):
    """Longest contiguous interval above ``threshold`` (the paper's tau = t2 - t1, physics.md 6.4).

    The duration of a run of consecutive samples with T > threshold is the sum of their dt; the
    result is the largest such duration (0 if never above). Vectorised with a cumulative sum that is
    reset at every sample not above the threshold.

    Parameters
    ----------
    values, dt, threshold, axis
        As in :func:`residence_time`.

    Returns
    -------
    float or numpy.ndarray
        Longest interval(s), shape of ``values`` without ``axis``.
    """
    v = np.moveaxis(np.asarray(values, dtype=np.float64), axis, -1)
    w = _time_weights(v, dt)
    above = v > threshold
    total = np.cumsum(np.where(above, w, 0.0), axis=-1)
    # total is non-decreasing, so the running maximum of its values at "not above" samples is its value
    # at the most recent reset.
    last_reset = np.maximum.accumulate(np.where(above, 0.0, total), axis=-1)
    longest = np.max(total - last_reset, axis=-1) if v.shape[-1] else np.zeros(v.shape[:-1])
    return float(longest) if np.ndim(longest) == 0 else longest
