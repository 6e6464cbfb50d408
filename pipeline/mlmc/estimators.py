"""Multilevel Monte Carlo (MLMC) over grids that double: the estimators, their diagnostics and Giles'
adaptive algorithm.

Pure numerics (numpy only, no I/O); the solver's coupled samples, the files and the product live in
:mod:`pipeline.mlmc.runs`.

Levels and corrections (Giles 2008, "Multilevel Monte Carlo path simulation", Oper. Res. 56:607-617; Giles
2015, "Multilevel Monte Carlo methods", Acta Numerica 24:259-328, Sec. 2). Level l = 0..L solves on the grid
of ``cells_0 2^l`` cells. One sample of level l is a *coupled pair* (P_l, P_{l-1}): the same random input
(the same bed) on grid l and on grid l-1, with P_{-1} = 0. Its correction is Y_l = P_l - P_{l-1}, and

    E[P_L] = sum_{l=0}^{L} E[Y_l],      Yhat = sum_l (1/N_l) sum_{n<N_l} Y_l^(n),
    Var[Yhat] = sum_l V_l / N_l,         V_l = Var[Y_l],

with independent samples within and across levels. The telescoping sum is exact only when the coarse member
of level l's pairs has the law of the fine member of level l-1's samples; :func:`consistency` measures that.

Quantities: every sample carries K outputs (columns). For an expectation E[g] the output is P_l = g_l. For an
exceedance P[g > T] the indicator is replaced by a smoothed one whose width shrinks with the level
(Giles, Nagapetyan & Ritter 2015, "Multilevel Monte Carlo approximation of distribution functions and
densities", SIAM/ASA J. Uncertainty Quantification 3:267-295, the smoothing function of their Sec. 2):

    P_l = G((g_l - T) / delta_l),   G(u) = 0 (u <= -1),  1 (u >= 1),
    G(u) = 1/2 + (15/16) (u - 2 u^3/3 + u^5/5)  (|u| < 1),

G' = K = (15/16)(1 - u^2)^2 on [-1, 1] (the biweight kernel: symmetric, of order 2). Since
E[G((g - T)/delta)] = int K(u) P[g > T + delta u] du, the smoothing bias against P[g > T] is
-(delta^2/2) mu_2 f'(T) + O(delta^4) with mu_2 = int u^2 K = 1/7 and f the density of g (exact for a
density linear on [T - delta, T + delta], zero for a constant one); G is C^1, which bounds |P_l - P_{l-1}| by |g_l - g_{l-1}| / delta_l * 15/16 where
both are inside the band. Width rule: delta_l = delta_0 2^(-q l) with delta_0 (in the units of g) and q
configured. Each correction uses delta_l on its fine member and delta_{l-1} on its coarse member, so the
sum still telescopes, to E[G((g_L - T)/delta_L)]: the smoothing bias of the finest level is part of the
bias that the bias test below measures, and it shrinks as levels are added. (GNR analyse a width that is
the same on every level, chosen from the target accuracy; a width that shrinks with the level is this
module's choice, made so that the adaptive bias test sees the smoothing bias. A fixed width would leave it
out of every correction.) The correction then also carries G_l(g_{l-1}) - G_{l-1}(g_{l-1}), which is
O(1) on a band of width ~delta_{l-1}: its variance is O(delta_l), so the indicators' beta is at most q
(1 for the default q = 1): they gain less from the levels than the smooth means do.

Diagnostics per level (Giles 2015, Sec. 3; his ``mlmc_test``): the mean and variance of Y_l and of P_l, the
cost per sample C_l (measured by the caller), the kurtosis of Y_l (a large kurtosis, > 100, means the
variance estimate from N_l samples is unreliable), and the consistency check of the telescoping identity.
Rates: E[Y_l] ~ 2^(-alpha l), V_l ~ 2^(-beta l), C_l ~ 2^(gamma l), fitted by least squares on log2 over the
levels l >= 1 (:func:`fit_rate`).

Allocation (Giles 2015, eq. 1.7 with the variance half of the mean-square error, eps^2/2):

    N_l = ceil( 2 eps^-2 sqrt(V_l / C_l) sum_{k=0}^{L} sqrt(V_k C_k) ),

which minimises sum N_l C_l subject to sum V_l/N_l = eps^2/2. With several outputs, each with its own eps,
N_l is the largest over the outputs.

Bias test (Giles 2015, Sec. 3.1): the remaining bias of level L is estimated as

    max(|E[Y_L]|, 2^-alpha |E[Y_{L-1}]|) / (2^alpha - 1),

and a level is added while it exceeds eps / sqrt(2) (the other half of eps^2), up to the last level
allowed; an allocation that stops there without passing the test says so (``converged`` False,
``bias_ok`` False), it never drops the bias silently.

Adaptive algorithm (Giles 2015, Algorithm 1): start with levels 0..L0 and N0 samples each; repeat: draw the
missing samples; update V_l (with Giles' guard for levels >= 2 against a small sample's zero estimate:
V_l >= V_{l-1} 2^-beta / 2, |E[Y_l]| >= |E[Y_{l-1}]| 2^-alpha / 2); set N_l; when no level needs more than
1 % more samples, test the bias and, if it fails, add level L+1 with V_{L+1} = V_L 2^-beta,
C_{L+1} = C_L 2^gamma and a target of max(N0, N_{L+1}) samples; stop when no sample is missing.
:func:`next_targets` is one pass of that loop (the workflow runs one pass per round), :func:`giles_mlmc`
the whole loop with a sampling callback (tests, small direct runs).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["smoothing_width", "smooth_step", "smoothed_exceedance", "exceedance_pair", "LevelStats", "level_stats", "estimate",
           "fit_rate", "rates", "optimal_samples", "bias_estimate", "kurtosis", "consistency", "Step",
           "next_targets", "giles_mlmc", "KURTOSIS_LIMIT", "CONVERGED_FRACTION", "MIN_RATE"]

#: A correction whose sample kurtosis exceeds this has an unreliable variance estimate (Giles' mlmc_test).
KURTOSIS_LIMIT = 100.0
#: The bias is tested once no level needs more than this fraction of extra samples (Giles' mlmc code).
CONVERGED_FRACTION = 0.01
#: Fitted alpha and beta are floored at this value (Giles' mlmc code), so that a noisy fit cannot stall
#: the bias test (alpha -> 0 makes 2^alpha - 1 vanish) or the extrapolation to a new level.
MIN_RATE = 0.5


# --------------------------------------------------------------------------------------------------
# Smoothed indicator
# --------------------------------------------------------------------------------------------------

def smoothing_width(level: int, width0: float, rate: float) -> float:
    """delta_l = width0 2^(-rate level): the smoothing width of level ``level`` (module docstring)."""
    return float(width0) * 2.0 ** (-float(rate) * int(level))


def smooth_step(u):
    """G(u): 0 for u <= -1, 1 for u >= 1, and the integral of the biweight kernel (15/16)(1 - u^2)^2 between."""
    u = np.asarray(u, dtype=np.float64)
    c = np.clip(u, -1.0, 1.0)
    inner = 0.5 + (15.0 / 16.0) * (c - (2.0 / 3.0) * c ** 3 + 0.2 * c ** 5)
    return np.where(u <= -1.0, 0.0, np.where(u >= 1.0, 1.0, inner))


def smoothed_exceedance(g, threshold, width):
    """G((g - T)/delta), the smoothed indicator of g > T; ``width`` 0 gives the indicator itself.

    ``g`` (n,) and ``threshold`` (K,) broadcast to (n, K). NaN in g stays NaN.
    """
    g = np.asarray(g, dtype=np.float64)[:, None]
    t = np.atleast_1d(np.asarray(threshold, dtype=np.float64))[None, :]
    if width == 0:
        return np.where(np.isnan(g), np.nan, (g > t).astype(np.float64))
    return np.where(np.isnan(g), np.nan, smooth_step((g - t) / float(width)))


def exceedance_pair(g_fine, g_coarse, thresholds, level: int, width0: float, rate: float):
    """The smoothed indicators of one level's coupled samples: (G((g_l - T)/delta_l), G((g_{l-1} - T)/
    delta_{l-1})), each (n, K) over the thresholds; the coarse member is None at level 0 (``g_coarse``
    ignored there). The two widths differ, so the corrections telescope to level L's smoothed indicator."""
    fine = smoothed_exceedance(g_fine, thresholds, smoothing_width(level, width0, rate))
    if level == 0:
        return fine, None
    return fine, smoothed_exceedance(g_coarse, thresholds, smoothing_width(level - 1, width0, rate))


# --------------------------------------------------------------------------------------------------
# Per-level statistics
# --------------------------------------------------------------------------------------------------

@dataclass
class LevelStats:
    """Statistics of one level's samples (all arrays (K,) over the outputs, ``cost`` a scalar).

    ``mean``/``var``: of the correction Y_l; ``mean_fine``/``var_fine``: of P_l; ``mean_coarse``/
    ``var_coarse``: of P_{l-1} (0 at level 0); ``cost``: mean cost per sample; ``n``: samples used.
    """

    n: int
    mean: np.ndarray
    var: np.ndarray
    kurtosis: np.ndarray
    mean_fine: np.ndarray
    var_fine: np.ndarray
    mean_coarse: np.ndarray
    var_coarse: np.ndarray
    cost: float


def kurtosis(y) -> np.ndarray:
    """Sample kurtosis E[(Y - m)^4] / V^2 per column of ``y`` (n, K) (moments with 1/n); NaN where V = 0."""
    y = np.asarray(y, dtype=np.float64)
    d = y - y.mean(axis=0)
    m2 = (d ** 2).mean(axis=0)
    m4 = (d ** 4).mean(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1.0) ** 2, np.nan)


def _var(x) -> np.ndarray:
    n = x.shape[0]
    return x.var(axis=0, ddof=1) if n > 1 else np.zeros(x.shape[1])


def level_stats(fine, coarse, cost) -> LevelStats:
    """Statistics of the samples of one level: ``fine`` P_l and ``coarse`` P_{l-1}, (n, K) each (``coarse``
    None at level 0), ``cost`` (n,) per sample. Variances are unbiased (ddof 1)."""
    fine = np.atleast_2d(np.asarray(fine, dtype=np.float64))
    if fine.shape[0] == 0:
        raise ValueError("a level needs at least one sample")
    coarse = np.zeros_like(fine) if coarse is None else np.atleast_2d(np.asarray(coarse, dtype=np.float64))
    if coarse.shape != fine.shape:
        raise ValueError(f"fine and coarse samples differ in shape: {fine.shape} vs {coarse.shape}")
    y = fine - coarse
    return LevelStats(fine.shape[0], y.mean(axis=0), _var(y), kurtosis(y), fine.mean(axis=0), _var(fine),
                      coarse.mean(axis=0), _var(coarse), float(np.mean(cost)))


def estimate(levels: list[LevelStats]) -> tuple[np.ndarray, np.ndarray]:
    """(sum_l E[Y_l] estimates, sum_l V_l / N_l): the MLMC estimate of E[P_L] and its sampling variance."""
    value = np.sum([s.mean for s in levels], axis=0)
    variance = np.sum([s.var / s.n for s in levels], axis=0)
    return value, variance


def consistency(levels: list[LevelStats]) -> np.ndarray:
    """Per level l >= 1 and output, |mean(P_{l-1}) at level l-1 - mean(P_{l-1}) at level l| divided by three
    standard errors of that difference (Giles' mlmc_test check of the telescoping identity): values above 1
    mean the coarse member of level l's pairs does not have the law of level l-1's samples (e.g. another
    bed). Shape (L+1, K), NaN at level 0."""
    out = np.full((len(levels), levels[0].mean.size), np.nan)
    for l in range(1, len(levels)):
        a, b = levels[l - 1], levels[l]
        se = np.sqrt(a.var_fine / a.n + b.var_coarse / b.n)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[l] = np.abs(a.mean_fine - b.mean_coarse) / (3.0 * se)
        out[l][(se == 0) & (a.mean_fine == b.mean_coarse)] = 0.0
    return out


# --------------------------------------------------------------------------------------------------
# Rates, allocation, bias
# --------------------------------------------------------------------------------------------------

def fit_rate(values) -> float:
    """Slope of log2 |values[l]| against l by least squares over the levels l >= 1 (NaN with fewer than two
    such levels or a non-positive value among them)."""
    v = np.abs(np.asarray(values, dtype=np.float64))
    l = np.arange(v.size)
    sel = l >= 1
    if sel.sum() < 2 or not np.all(v[sel] > 0) or not np.all(np.isfinite(v[sel])):
        return math.nan
    return float(np.polyfit(l[sel], np.log2(v[sel]), 1)[0])


def rates(levels: list[LevelStats]) -> tuple[np.ndarray, np.ndarray, float]:
    """Fitted (alpha (K,), beta (K,), gamma): -slope of |E[Y_l]|, -slope of V_l, slope of C_l (l >= 1)."""
    K = levels[0].mean.size
    means = np.array([s.mean for s in levels])
    variances = np.array([s.var for s in levels])
    alpha = np.array([-fit_rate(means[:, k]) for k in range(K)])
    beta = np.array([-fit_rate(variances[:, k]) for k in range(K)])
    gamma = fit_rate([s.cost for s in levels])
    return alpha, beta, gamma


def optimal_samples(V, C, eps) -> np.ndarray:
    """N_l = ceil(2 eps^-2 sqrt(V_l/C_l) sum_k sqrt(V_k C_k)) for one output (V (L+1,), C (L+1,), eps > 0)."""
    V = np.maximum(np.asarray(V, dtype=np.float64), 0.0)
    C = np.asarray(C, dtype=np.float64)
    if np.any(C <= 0) or not eps > 0:
        raise ValueError("costs and eps must be positive")
    total = np.sum(np.sqrt(V * C))
    n = np.ceil(2.0 / eps ** 2 * np.sqrt(V / C) * total)
    return n.astype(np.int64)


def bias_estimate(means, alpha) -> float:
    """max(|E[Y_L]|, 2^-alpha |E[Y_{L-1}]|) / (2^alpha - 1) from the level means of one output."""
    m = np.abs(np.asarray(means, dtype=np.float64))
    a = float(alpha)
    last = m[-1] if m.size < 2 else max(m[-1], m[-2] * 2.0 ** -a)
    return float(last / (2.0 ** a - 1.0))


def _guarded(means, variances, alpha, beta):
    """Giles' guard for levels >= 2 (module docstring): floors from the previous level, in level order."""
    m = np.abs(np.array(means, dtype=np.float64))
    v = np.array(variances, dtype=np.float64)
    for l in range(2, m.shape[0]):
        m[l] = np.maximum(m[l], 0.5 * m[l - 1] * 2.0 ** -alpha)
        v[l] = np.maximum(v[l], 0.5 * v[l - 1] * 2.0 ** -beta)
    return m, v


@dataclass
class Step:
    """One pass of Giles' loop: the targets N_l (samples that must exist, levels 0..L) and its findings."""

    targets: np.ndarray
    done: bool
    converged: bool
    bias_ok: bool
    added_level: bool
    bias: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    gamma: float
    optimal: np.ndarray
    notes: list = field(default_factory=list)


def _rate_or(fixed, fitted, floor=None):
    out = np.where(np.isfinite(fitted), fitted, np.nan) if fixed is None else np.full_like(fitted, float(fixed))
    if floor is not None:
        out = np.where(np.isfinite(out), np.maximum(out, floor), floor)
    return out


def next_targets(levels: list[LevelStats], counts, eps, max_levels: int, n_initial: int,
                 alpha=None, beta=None, gamma=None) -> Step:
    """One pass of Giles' Algorithm 1 after the samples of ``levels`` (levels 0..L) were drawn.

    ``counts`` (L+1,): samples drawn per level (failed ones included; the statistics use the valid ones);
    ``eps`` (K,): target RMSE per output; ``max_levels``: levels allowed (L + 1 <= max_levels);
    ``n_initial``: N0, also the least target of a level that is added; ``alpha``/``beta``/``gamma``: fixed
    rates, or None to use the fitted ones (alpha and beta floored at MIN_RATE; gamma, when it cannot be
    fitted, from the last two levels' costs).

    Returns the new targets (never below ``counts``), ``done`` when no sample is missing, ``converged`` when
    done with the bias test passed, and ``bias_ok`` False when the test failed at the last level allowed.
    """
    counts = np.asarray(counts, dtype=np.int64)
    eps = np.atleast_1d(np.asarray(eps, dtype=np.float64))
    L = len(levels) - 1
    a_fit, b_fit, g_fit = rates(levels)
    a = _rate_or(alpha, a_fit, MIN_RATE)
    b = _rate_or(beta, b_fit, MIN_RATE)
    if gamma is not None:
        g = float(gamma)
    elif math.isfinite(g_fit):
        g = g_fit
    else:
        g = math.log2(levels[-1].cost / levels[-2].cost) if L >= 1 else 2.0
    K = eps.size
    means = np.array([s.mean for s in levels])
    variances = np.array([s.var for s in levels])
    costs = np.array([s.cost for s in levels])
    m = np.empty_like(means)
    v = np.empty_like(variances)
    for k in range(K):
        m[:, k], v[:, k] = _guarded(means[:, k], variances[:, k], a[k], b[k])

    def optimal(v, c):
        return np.max([optimal_samples(v[:, k], c, eps[k]) for k in range(K)], axis=0)

    n_opt = optimal(v, costs)
    missing = np.maximum(0, n_opt - counts)
    notes = []
    added = False
    bias = np.array([bias_estimate(m[:, k], a[k]) for k in range(K)])
    bias_ok = True
    if np.all(missing <= CONVERGED_FRACTION * counts):
        failing = bias > eps / math.sqrt(2.0)
        if failing.any():
            if L + 1 >= max_levels:
                bias_ok = False
                notes.append(f"bias test failed at the last level allowed (L = {L}) for outputs "
                             f"{np.flatnonzero(failing).tolist()}: the estimate is not within eps")
            else:
                added = True
                v = np.vstack([v, v[-1] * 2.0 ** -b])
                costs = np.append(costs, costs[-1] * 2.0 ** g)
                counts = np.append(counts, 0)
                n_opt = optimal(v, costs)
                n_opt[-1] = max(n_opt[-1], int(n_initial))
                missing = np.maximum(0, n_opt - counts)
    targets = counts + missing
    done = not added and int(missing.sum()) == 0
    converged = done and bias_ok and bool(np.all(bias <= eps / math.sqrt(2.0)))
    return Step(targets, done, converged, bias_ok, added, bias, a, b, g, n_opt, notes)


def giles_mlmc(sampler: Callable[[int, int, int], tuple], eps, n_initial: int, start_levels: int,
               max_levels: int, max_passes: int = 100, alpha=None, beta=None, gamma=None) -> dict:
    """Giles' Algorithm 1 with a sampling callback.

    ``sampler(level, start, count)`` returns (fine (count, K), coarse (count, K) or None at level 0,
    cost (count,)) for the samples start..start+count-1 of ``level``. Starts with levels
    0..start_levels-1 and ``n_initial`` samples each. Returns a dict: ``value``, ``variance`` (sampling),
    ``levels`` (LevelStats), ``counts``, ``step`` (the last Step), ``passes``.
    """
    if start_levels < 1 or start_levels > max_levels:
        raise ValueError(f"start_levels must be in 1..max_levels, got {start_levels}")
    fine: list = []
    coarse: list = []
    cost: list = []
    targets = np.full(start_levels, int(n_initial), dtype=np.int64)
    counts = np.zeros(0, dtype=np.int64)
    step = None
    for passes in range(1, max_passes + 1):
        for l, target in enumerate(targets):
            have = counts[l] if l < counts.size else 0
            if l >= len(fine):
                fine.append([])
                coarse.append([])
                cost.append([])
            if target > have:
                f, c, w = sampler(l, int(have), int(target - have))
                fine[l].append(np.atleast_2d(np.asarray(f, dtype=np.float64)).reshape(int(target - have), -1))
                coarse[l].append(None if c is None else np.asarray(c, dtype=np.float64).reshape(int(target - have), -1))
                cost[l].append(np.asarray(w, dtype=np.float64))
        counts = np.asarray(targets, dtype=np.int64).copy()
        stats = [level_stats(np.concatenate(fine[l]), None if l == 0 else np.concatenate(coarse[l]),
                             np.concatenate(cost[l])) for l in range(counts.size)]
        step = next_targets(stats, counts, eps, max_levels, n_initial, alpha, beta, gamma)
        if step.done:
            break
        targets = step.targets
    value, variance = estimate(stats)
    return {"value": value, "variance": variance, "levels": stats, "counts": counts, "step": step,
            "passes": passes}
