"""Subset simulation: small exceedance probabilities P[g(Z) > t] for a standard-normal input Z ~ N(0, I_d).

Pure numerics (numpy only, no I/O); the solver's performance function, the files and the level loop (one
job per level: :func:`first_level`, then :func:`next_level` until :func:`should_stop`) live in
:mod:`pipeline.rare.study`.

Algorithm (Au & Beck 2001, "Estimation of small failure probabilities in high dimensions by subset
simulation", Prob. Eng. Mech. 16:263-277):

- level 0: N independent samples of Z;
- level j -> j+1: the intermediate threshold b_{j+1} is the (1 - p0) sample quantile of g at level j
  (midpoint of the two order statistics around it), the N_c = p0 N samples above it are the seeds, and
  each seed starts a Markov chain of N_s = N / N_c states (the seed is the chain's first state, Au & Beck
  Sec. 4) whose stationary law is N(0, I) conditioned on {g > b_{j+1}};
- P[g > t] = p_1 p_2 ... p_j P_j(t), with p_i the fraction of level i-1 above b_i and P_j(t) the
  fraction of level j above t, for the last level j whose conditioning threshold is below t. One run gives
  the whole curve t -> P[g > t] (the complementary CDF across levels).

Markov chains: preconditioned Crank-Nicolson (pCN) with adaptive scaling, the conditional sampling of
Papaioannou, Betz, Zwirglmaier & Straub 2015, "MCMC algorithms for subset simulation", Prob. Eng. Mech.
41:89-103, Sec. 4.3 / Algorithm 5: the proposal v = rho u + s xi, xi ~ N(0, I), s = min(1, lambda),
rho = sqrt(1 - s^2). It is reversible with respect to N(0, I), so a move is accepted exactly when
g(v) > b (no density ratio), and its acceptance does not degrade with the dimension. (Papaioannou et al.
scale s per component by the seeds' sample standard deviation, s_k = min(1, lambda sigma_k); that choice
failed the bias check of the sum-of-exponentials case in tests/test_rare.py, so the unit scaling
sigma_k = 1 is used.) The scale
lambda starts at 0.6 and is adapted towards the acceptance rate a* = 0.44 by
log lambda <- log lambda + (a_hat - a*) / sqrt(i) (Papaioannou et al. eq. 27). Here all chains of a level
advance together, one step at a time (one batched evaluation of g per step, which is what the solver's
SIMD lanes want), and a_hat is the acceptance over the chains in the i-th step of the level; lambda is
carried to the next level.

Coefficient of variation (Au & Beck 2001, eqs. 27-29): for a level with indicator I_{c,l} = 1[g > b]
over chains c = 1..N_c, states l = 1..N_s and fraction p,

    delta^2 = (1 - p) / (N p) (1 + gamma),   gamma = 2 sum_{k=1}^{N_s-1} (1 - k/N_s) rho(k),
    rho(k) = R(k) / R(0),  R(k) = 1/(N - k N_c) sum_c sum_{l=1}^{N_s-k} I_{c,l} I_{c,l+k} - p^2,

(level 0 has independent samples, gamma = 0). The total is delta^2 = sum_i delta_i^2, which, as in Au &
Beck (their eq. 30 lower bound), ignores the correlation between the levels' estimates (the seeds of a
level are samples of the previous one); the test suite measures how well it covers the observed spread.
The 95 % interval is log-normal, P exp(+-1.96 sqrt(log(1 + delta^2))), which stays positive.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["Level", "Estimate", "SeededStreams", "chain_cov2", "first_level", "select_seeds", "next_level",
           "should_stop", "estimate", "conditional_fractions"]

#: Target acceptance rate of the aCS scale adaptation (Papaioannou et al. 2015, Sec. 4.3).
TARGET_ACCEPTANCE = 0.44
#: Initial aCS scale lambda (Papaioannou et al. 2015, Algorithm 5).
INITIAL_SCALE = 0.6
#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


@dataclass
class Level:
    """One level of subset simulation.

    ``g`` has shape (n_chains, n_steps): level 0 is (N, 1) (independent samples), a chain level
    (N_c, N_s) with the seed in column 0.  ``z`` (same leading shape, plus the dimension) may be None for
    levels that are only needed for estimation.  ``threshold`` is the level's conditioning threshold
    b_j (-inf for level 0): every state of the level has g > b_j.
    """

    threshold: float
    g: np.ndarray
    z: np.ndarray | None = None
    scale: float = INITIAL_SCALE
    acceptance: float = math.nan
    n_runs: int = 0
    extra: dict = field(default_factory=dict)


@dataclass
class Estimate:
    """P[g > t] with the Au-Beck CoV, a log-normal 95 % interval and the level it was read from."""

    t: float
    P: float
    cov: float
    lo: float
    hi: float
    level: int


class SeededStreams:
    """One independent stream per sample (level 0) and per chain (levels >= 1).

    Stream of level-0 sample i: ``SeedSequence(seed, spawn_key=key + (0, i))``; of chain c at level j:
    ``spawn_key=key + (j, c)``. A sample's or chain's numbers therefore do not depend on how the level is
    split into batches or jobs.
    """

    def __init__(self, seed: int, key: tuple[int, ...]):
        self.seed = int(seed)
        self.key = tuple(int(k) for k in key)

    def _rng(self, level: int, index: int) -> np.random.Generator:
        seq = np.random.SeedSequence(self.seed, spawn_key=self.key + (int(level), int(index)))
        return np.random.Generator(np.random.PCG64(seq))

    def level0(self, n: int, dim: int) -> np.ndarray:
        return np.stack([self._rng(0, i).standard_normal(dim) for i in range(n)])

    def chains(self, level: int, n_chains: int, n_moves: int, dim: int) -> np.ndarray:
        return np.stack([self._rng(level, c).standard_normal((n_moves, dim)) for c in range(n_chains)])


def chain_cov2(indicator: np.ndarray) -> tuple[float, float, float]:
    """(p, delta^2, gamma) of a level's fraction from its (n_chains, n_steps) indicator (Au & Beck 2001).

    delta^2 = (1 - p)/(N p) (1 + gamma) with gamma from the indicator's autocorrelation along the chains
    (module docstring). p = 0 gives delta^2 = inf; p = 1 gives 0.
    """
    ind = np.asarray(indicator, dtype=np.float64)
    if ind.ndim != 2:
        raise ValueError(f"indicator must be (n_chains, n_steps), got shape {ind.shape}")
    n_chains, n_steps = ind.shape
    n = ind.size
    p = float(ind.mean())
    if p == 0.0:
        return p, math.inf, math.nan
    if p == 1.0:
        return p, 0.0, 0.0
    r0 = p * (1.0 - p)
    gamma = 0.0
    for k in range(1, n_steps):
        rk = float((ind[:, :-k] * ind[:, k:]).sum()) / (n - k * n_chains) - p * p
        gamma += 2.0 * (1.0 - k / n_steps) * rk / r0
    return p, (1.0 - p) / (n * p) * (1.0 + gamma), gamma


def first_level(g: Callable[[np.ndarray], np.ndarray], dim: int, n: int, streams) -> Level:
    """Level 0: ``n`` independent standard-normal samples and their g, evaluated in one batch."""
    z = streams.level0(n, dim)
    gz = np.asarray(g(z), dtype=np.float64)
    return Level(-math.inf, gz.reshape(n, 1), z.reshape(n, 1, dim), INITIAL_SCALE, math.nan, n)


def select_seeds(level: Level, p0: float) -> tuple[float, np.ndarray, float]:
    """Next threshold b, the flat indices of the N_c = p0 N seeds, and the conditional fraction p.

    b is the midpoint of the (N - N_c)-th and (N - N_c + 1)-th order statistics of g (Au & Beck 2001).
    With ties at b (e.g. failed runs with g = -inf, or a plateau of g) fewer than N_c samples exceed b; the
    seeds are then those samples, repeated cyclically to N_c chains (each chain has its own random numbers).
    An empty set (no sample above b) returns an empty index array.
    """
    gf = level.g.reshape(-1)
    n = gf.size
    n_c = int(round(p0 * n))
    order = np.argsort(-gf, kind="stable")
    hi, lo = gf[order[n_c - 1]], gf[order[n_c]]
    b = 0.5 * (hi + lo) if np.isfinite(hi) and np.isfinite(lo) else lo
    above = np.flatnonzero(gf > b)
    p = above.size / n
    if above.size == 0:
        return float(b), above, 0.0
    above = above[np.argsort(-gf[above], kind="stable")]
    seeds = np.resize(above, n_c)
    return float(b), seeds, p


def next_level(level: Level, p0: float, g: Callable[[np.ndarray], np.ndarray], streams, index: int) -> Level:
    """Level ``index`` from the previous ``level`` by pCN chains started at its seeds (module docstring)."""
    if level.z is None:
        raise ValueError("the previous level's samples z are needed to start the chains")
    b, seeds, p = select_seeds(level, p0)
    if seeds.size == 0:
        raise ValueError("no sample above the next threshold: cannot start the chains")
    gf = level.g.reshape(-1)
    zf = level.z.reshape(gf.size, -1)
    dim = zf.shape[1]
    n = gf.size
    n_c = seeds.size
    n_s = n // n_c
    u = zf[seeds].copy()
    gu = gf[seeds].copy()
    z_out = np.empty((n_c, n_s, dim))
    g_out = np.empty((n_c, n_s))
    z_out[:, 0], g_out[:, 0] = u, gu
    xi = streams.chains(index, n_c, n_s - 1, dim)
    lam = level.scale
    accepted = 0
    for i in range(1, n_s):
        s = min(1.0, lam)
        rho = math.sqrt(1.0 - s * s)
        v = rho * u + s * xi[:, i - 1]
        gv = np.asarray(g(v), dtype=np.float64)
        acc = gv > b
        u = np.where(acc[:, None], v, u)
        gu = np.where(acc, gv, gu)
        z_out[:, i], g_out[:, i] = u, gu
        a_hat = float(acc.mean())
        accepted += int(acc.sum())
        lam = math.exp(math.log(lam) + (a_hat - TARGET_ACCEPTANCE) / math.sqrt(i))
    return Level(b, g_out, z_out, lam, accepted / max(n_c * (n_s - 1), 1), n_c * (n_s - 1),
                 {"p_cond": p})


def conditional_fractions(levels: list[Level]) -> list[tuple[float, float, float]]:
    """(p_i, delta_i^2, gamma_i) of the fraction of level i-1 above b_i, for i = 1..len(levels)-1."""
    out = []
    for prev, cur in zip(levels[:-1], levels[1:]):
        out.append(chain_cov2(prev.g > cur.threshold))
    return out


def estimate(levels: list[Level], t: float) -> Estimate:
    """P[g > t] from the levels (module docstring), read from the last level whose threshold is < t.

    When no sample of that level exceeds t the estimate is 0 with an undefined CoV (NaN) and interval
    (0, NaN): the run did not reach t.
    """
    t = float(t)
    j = max(i for i, lev in enumerate(levels) if lev.threshold < t)
    P, cov2 = 1.0, 0.0
    for p, d2, _ in conditional_fractions(levels[: j + 1]):
        P *= p
        cov2 += d2
    p, d2, _ = chain_cov2(levels[j].g > t)
    P *= p
    if p == 0.0:
        return Estimate(t, 0.0, math.nan, 0.0, math.nan, j)
    cov2 += d2
    cov = math.sqrt(cov2)
    w = Z95 * math.sqrt(math.log1p(cov2))
    return Estimate(t, P, cov, P * math.exp(-w), P * math.exp(w), j)


def should_stop(levels: list[Level], p0: float, stop_threshold: float, p_min: float, max_levels: int) -> bool:
    """True when no further level is needed or allowed.

    Stop when (a) the next threshold would reach ``stop_threshold`` (the last level then resolves it with
    a fraction >= p0), (b) the probability of the next level would be <= ``p_min`` (the curve has reached
    p_min), (c) ``max_levels`` levels exist, or (d) no sample is above the next threshold.
    """
    if len(levels) >= max_levels:
        return True
    b, seeds, p = select_seeds(levels[-1], p0)
    if seeds.size == 0 or b >= stop_threshold:
        return True
    P_next = p * math.prod(c[0] for c in conditional_fractions(levels))
    return P_next <= p_min
