"""Subset simulation in memory: the level loop of pipeline/rare/subset.py for an analytic performance function.

The study (pipeline/rare/study.py ``run_level``) runs one level per job and keeps the levels in files; the
tests run the same library functions in one process: :func:`pipeline.rare.subset.first_level`, then
:func:`pipeline.rare.subset.next_level` until :func:`pipeline.rare.subset.should_stop` (physics.md 6.5).
This is a driver, not an independent reference: tests/test_rare.py checks what it returns (the library's
levels, CoV and intervals) against closed-form probabilities.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from pipeline.rare.subset import Level, first_level, next_level, should_stop

__all__ = ["GeneratorStreams", "subset_simulation"]


class GeneratorStreams:
    """Random numbers from one numpy Generator (fast, but a sample depends on the order of the calls; the
    study uses pipeline.rare.subset.SeededStreams)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def level0(self, n: int, dim: int) -> np.ndarray:
        return self.rng.standard_normal((n, dim))

    def chains(self, level: int, n_chains: int, n_moves: int, dim: int) -> np.ndarray:
        return self.rng.standard_normal((n_chains, n_moves, dim))


def subset_simulation(g: Callable[[np.ndarray], np.ndarray], dim: int, *, p0: float = 0.1, n: int = 1000,
                      max_levels: int = 20, stop_threshold: float = math.inf, p_min: float = 0.0,
                      streams=None, rng: np.random.Generator | None = None) -> list[Level]:
    """Run subset simulation for the exceedance of ``g`` (a vectorised map (m, dim) -> (m,)).

    Parameters
    ----------
    g : callable
        Performance function on a batch of standard-normal vectors; the event is {g > t}.
    dim : int
        Dimension of Z.
    p0 : float
        Conditional probability of a level, 0 < p0 <= 0.5, with p0 n an integer dividing n.
    n : int
        Samples per level.
    max_levels, stop_threshold, p_min :
        Stopping rules, see :func:`pipeline.rare.subset.should_stop`.
    streams, rng :
        Source of random numbers: a :class:`pipeline.rare.subset.SeededStreams` / :class:`GeneratorStreams`,
        or a Generator.

    Returns
    -------
    list of Level
        Pass it to :func:`pipeline.rare.subset.estimate` for P[g > t] at any t.
    """
    n_c = p0 * n
    if not (0.0 < p0 <= 0.5) or abs(n_c - round(n_c)) > 1e-9 or round(n_c) < 1 or n % round(n_c):
        raise ValueError(f"p0 * n must be a positive integer dividing n, got p0={p0}, n={n}")
    if streams is None:
        streams = GeneratorStreams(rng if rng is not None else np.random.default_rng())
    levels = [first_level(g, dim, n, streams)]
    while not should_stop(levels, p0, stop_threshold, p_min, max_levels):
        levels.append(next_level(levels[-1], p0, g, streams, len(levels)))
    return levels
