"""The compaction front and the bed material in one realization's (or the ensemble mean's) profile at one
saved frame (physics.md 4.5, 6.4, 11): the first bed cell from the piston, the front cell and its interpolated
position, the front level (halfway between the initial and the compacted alpha_s) and the front-following
probe (the peak T_ps of bed material within a window of the front).  Every product, study and estimator
that locates a front calls these."""
from __future__ import annotations

import numpy as np

from solver.state import BED_FRACTION


def first_bed_cell(inflow):
    """Index of the first cell (from the piston) that holds bed material (inflow_fraction < 0.5); the
    injected material fills the cells before it.  len(inflow) if there is none."""
    bed = np.where(np.asarray(inflow) < BED_FRACTION)[0]
    return int(bed[0]) if bed.size else len(inflow)


def front_cell(alpha, level, start=0):
    """Index of the first cell from ``start`` (the first bed cell) whose alpha_s falls below ``level``:
    the compaction front.

    Scanning from the compacted side is robust to random cells ahead of the front that exceed the level.
    Returns -1 when the profile never falls below the level.
    """
    below = np.where(alpha[start:] < level)[0]
    return int(below[0] + start) if below.size else -1


def front_position(alpha, x, level, start=0):
    """Interpolated position (m) where alpha_s first falls below ``level`` (from ``start``, the first bed
    cell, towards the wall), between the front cell and the cell before it; NaN if it never does, or if it
    is below the level from ``start`` on (no compacted bed to interpolate from)."""
    i = front_cell(alpha, level, start)
    if i <= start:
        return np.nan
    f = (alpha[i - 1] - level) / (alpha[i - 1] - alpha[i])
    return x[i - 1] + f * (x[i] - x[i - 1])


def front_levels(mean_alpha_th, alpha_init, start=0):
    """Compacted alpha_s (the maximum of the ensemble mean at t_h over the bed, from ``start``) and the
    front level halfway to it."""
    compacted = float(np.nanmax(mean_alpha_th[start:]))
    return compacted, 0.5 * (alpha_init + compacted)


def ensemble_front_level(mean_alpha_th, mean_inflow_th, alpha_init):
    """The front rule of an ensemble's front-following probe at t_h, one owner for every ensemble product
    (the Monte Carlo products, the convergence study's Monte Carlo part): ``(start, compacted, level)``, the
    first bed cell of the ensemble-mean tracer (:func:`first_bed_cell`), the compacted alpha_s and the front
    level of the ensemble-mean profile from there (:func:`front_levels`).  Estimators whose samples must not
    depend on each other (subset simulation, MLMC, sensitivity) take the level of the uniform mean bed instead
    (:func:`pipeline.rare.study.front_level`).  ``start`` is the profile's length when no bed is left, and
    then the level is NaN."""
    start = first_bed_cell(mean_inflow_th)
    if start >= len(mean_alpha_th):
        return start, np.nan, np.nan
    compacted, level = front_levels(mean_alpha_th, alpha_init, start)
    return start, compacted, level


def window_half_cells(front_window, dx):
    """Half-width, in whole cells, of the front-following window ``analysis.probe.front_window`` (m) on a
    grid of spacing ``dx``: round(front_window / dx), so the window is the same length of bed on every grid
    (1.6e-4 m is +-2 cells of the 200-cell paper grid)."""
    return int(round(float(front_window) / float(dx)))


def window_around(cell, half, nx):
    """The cells within ``half`` cells of ``cell`` on a grid of ``nx`` cells, as a slice."""
    return slice(max(cell - half, 0), min(cell + half + 1, nx))


def front_peak(alpha, T, inflow, level, half):
    """The front-following probe of one realization's profiles at t_h (physics.md 11): ``(cell, peak)``,
    the front cell (:func:`front_cell` at ``level``, searched from :func:`first_bed_cell`; -1 if none) and
    the peak T_ps (K) of the bed material within ``half`` cells of it (:func:`window_around`); the peak is
    NaN without a front or without bed material in the window."""
    inflow = np.asarray(inflow)
    cell = front_cell(alpha, level, first_bed_cell(inflow))
    if cell < 0:
        return cell, np.nan
    w = window_around(cell, half, len(alpha))
    bed_T = np.where(inflow[w] < BED_FRACTION, np.asarray(T)[w], np.nan)
    return cell, (float(np.nanmax(bed_T)) if np.isfinite(bed_T).any() else np.nan)
