"""Multilevel Monte Carlo (pipeline.mlmc.estimators) on a synthetic level hierarchy with known rates and a known limit.

The hierarchy: X ~ Gamma(2, 1/2) (mean 1), and on level l

    P_l = X + a 2^(-alpha l) + Z_l,     Z_l = sum_{j > l} s 2^(-beta j / 2) eta_j,

with eta_j independent, unit variance (Laplace for the level's own eta, so the corrections are not Gaussian).
A coupled sample of level l shares X, Z_l and eta_l between P_l and P_{l-1} = X + a 2^(-alpha (l-1)) +
s 2^(-beta l / 2) eta_l + Z_l, so

    Y_l = P_l - P_{l-1} = -a (2^alpha - 1) 2^(-alpha l) - s 2^(-beta l / 2) eta_l,
    E[Y_l] ~ 2^(-alpha l),  Var[Y_l] = s^2 2^(-beta l),  E[P_L] - E[X] = a 2^(-alpha L),

and each sample costs 2^(gamma l). E[g] = lim E[P_L] = E[X] = 1. Z_l ~ N(0, s^2 2^(-beta (l+1)) /
(1 - 2^-beta)) is drawn directly. The estimator is not exact: every level is noisy and the finest level
carries a bias that only the bias test can remove.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from pipeline.mlmc import estimators as mlmc

A, ALPHA, S, BETA, GAMMA = 0.5, 1.0, 0.5, 2.0, 1.5
TRUTH = 1.0  # E[X]


def _sampler(rng, a=A, s=S, x_var=True):
    def sampler(level, start, n):
        x = rng.gamma(2.0, 0.5, n) if x_var else np.full(n, TRUTH)
        z = rng.standard_normal(n) * s * math.sqrt(2.0 ** (-BETA * (level + 1)) / (1.0 - 2.0 ** -BETA))
        fine = x + a * 2.0 ** (-ALPHA * level) + z
        cost = np.full(n, 2.0 ** (GAMMA * level))
        if level == 0:
            return fine[:, None], None, cost
        eta = rng.laplace(0.0, 1.0 / math.sqrt(2.0), n)
        coarse = x + a * 2.0 ** (-ALPHA * (level - 1)) + s * 2.0 ** (-BETA * level / 2.0) * eta + z
        return fine[:, None], coarse[:, None], cost
    return sampler


# --------------------------------------------------------------------------------------------------
# The estimator's error against the target RMSE
# --------------------------------------------------------------------------------------------------

def test_error_within_target_rmse_over_100_repetitions():
    """Giles' algorithm at eps = 0.03 from levels 0..2, 100 independent repetitions (fixed seeds).

    The algorithm promises a mean-square error <= eps^2 (half bias^2, half variance): the realized RMSE over
    the repetitions must not exceed eps. Per repetition, |error| <= eps cannot hold in 90 % of the runs for
    an RMSE of eps split this way (a Gaussian error of standard deviation eps/sqrt(2) alone stays within eps
    in 84 % of runs, and the admissible bias eps/sqrt(2) lowers that to 66 %), so the per-repetition bound
    checked is 70 of 100. A wrong allocation (eps instead of eps^2, a missing factor 2) raises the RMSE by
    sqrt(2) or more; a skipped bias test leaves the bias a 2^-2 = 6 eps; both fail.
    """
    eps = 0.03
    errors, finest = [], []
    for rep in range(100):
        rng = np.random.default_rng(np.random.SeedSequence(20150101, spawn_key=(rep,)))
        res = mlmc.giles_mlmc(_sampler(rng), [eps], n_initial=200, start_levels=3, max_levels=12)
        assert res["step"].converged
        errors.append(float(res["value"][0]) - TRUTH)
        finest.append(len(res["levels"]) - 1)
    errors = np.array(errors)
    rmse = math.sqrt(np.mean(errors ** 2))
    within = int(np.sum(np.abs(errors) <= eps))
    assert rmse <= eps, (rmse, within)
    assert within >= 70, (rmse, within)
    # the bias a 2^-L <= eps/sqrt(2) needs L >= 5 (a 2^-4 = 1.47 eps/sqrt(2)); the noisy test may stop at 4
    assert min(finest) >= 4 and np.mean(np.array(finest) >= 5) >= 0.5


# --------------------------------------------------------------------------------------------------
# Rates, allocation, bias test
# --------------------------------------------------------------------------------------------------

def test_rate_fits_recover_the_set_rates():
    rng = np.random.default_rng(7)
    sampler = _sampler(rng)
    levels = []
    for level in range(7):
        f, c, w = sampler(level, 0, 40_000)
        levels.append(mlmc.level_stats(f, c, w))
    alpha, beta, gamma = mlmc.rates(levels)
    assert alpha[0] == pytest.approx(ALPHA, abs=0.05)
    assert beta[0] == pytest.approx(BETA, abs=0.05)
    assert gamma == pytest.approx(GAMMA, abs=1e-12)
    # the level variances against the closed form s^2 2^(-beta l)
    for level in range(1, 7):
        assert levels[level].var[0] == pytest.approx(S ** 2 * 2.0 ** (-BETA * level), rel=0.05)


def test_fit_rate_is_least_squares_on_log2_over_levels_from_one():
    # level 0 is ignored (it would pull the slope); three exact powers and one off by a factor 2
    values = [123.0, 2.0 ** -1, 2.0 ** -3, 2.0 ** -5 * 2.0]
    # log2: -1, -3, -4 at l = 1, 2, 3: slope of the least-squares line = -1.5
    assert mlmc.fit_rate(values) == pytest.approx(-1.5, abs=1e-12)
    assert math.isnan(mlmc.fit_rate([1.0, 0.5]))  # a single level >= 1


def test_allocation_against_a_hand_derived_case():
    """V = (9, 1), C = (1, 4), eps = 1: sum sqrt(V C) = 3 + 2 = 5, N_0 = ceil(2 * 3 * 5) = 30,
    N_1 = ceil(2 * (1/2) * 5) = 5, and the variance sum V/N = 0.3 + 0.2 = eps^2 / 2."""
    n = mlmc.optimal_samples([9.0, 1.0], [1.0, 4.0], 1.0)
    assert n.tolist() == [30, 5]
    assert 9.0 / n[0] + 1.0 / n[1] == pytest.approx(0.5, abs=1e-15)
    # eps = 2: N_0 = ceil(2/4 * 3 * 5) = 8 (7.5 rounded up), N_1 = ceil(2/4 * 1/2 * 5) = 2 (1.25 up)
    assert mlmc.optimal_samples([9.0, 1.0], [1.0, 4.0], 2.0).tolist() == [8, 2]


def test_allocation_minimises_the_cost_at_the_variance_target():
    """The continuous optimum: any other split with the same sum V_l / N_l costs more."""
    V, C, eps = np.array([3.0, 0.7, 0.2, 0.04]), np.array([1.0, 3.0, 11.0, 40.0]), 0.05
    total = np.sum(np.sqrt(V * C))
    n = 2.0 / eps ** 2 * np.sqrt(V / C) * total  # before the ceiling
    assert np.sum(V / n) == pytest.approx(eps ** 2 / 2, rel=1e-12)
    best = np.sum(n * C)
    rng = np.random.default_rng(3)
    for _ in range(200):
        m = n * np.exp(0.3 * rng.standard_normal(4))
        m *= np.sum(V / m) / (eps ** 2 / 2)  # back onto the variance target
        assert np.sum(m * C) >= best * (1 - 1e-12)
    assert np.array_equal(mlmc.optimal_samples(V, C, eps), np.ceil(n).astype(np.int64))


def test_bias_estimate_takes_the_larger_of_the_last_two_levels():
    # |Y_L| = 0.01, |Y_{L-1}| 2^-alpha = 0.08/2 = 0.04: the previous level dominates
    assert mlmc.bias_estimate([1.0, 0.08, 0.01], 1.0) == pytest.approx(0.04)
    assert mlmc.bias_estimate([1.0, 0.02, 0.03], 1.0) == pytest.approx(0.03)
    assert mlmc.bias_estimate([1.0, 0.02, 0.03], 2.0) == pytest.approx(0.01)  # / (2^2 - 1)


def test_bias_test_adds_levels_until_the_bias_is_below_eps_over_sqrt2():
    """A noise-free hierarchy (X = 1, s = 0): E[Y_l] = -a 2^-l exactly, the bias of level L is a 2^-L.
    With a = 1, eps = 0.03 (eps/sqrt(2) = 0.0212): 2^-5 = 0.031 fails, 2^-6 = 0.016 passes, so the
    algorithm, started at L = 2, must end at L = 6, with nothing but the initial samples drawn."""
    rng = np.random.default_rng(0)
    res = mlmc.giles_mlmc(_sampler(rng, a=1.0, s=0.0, x_var=False), [0.03], n_initial=10, start_levels=3,
                          max_levels=12)
    assert len(res["levels"]) - 1 == 6
    assert res["step"].converged and res["step"].bias[0] == pytest.approx(2.0 ** -6, rel=1e-9)
    assert res["value"][0] == pytest.approx(TRUTH + 2.0 ** -6, rel=1e-12)
    assert res["counts"].tolist() == [10] * 7
    # eps = 0.05 (eps/sqrt(2) = 0.035): 2^-5 passes: one level fewer
    res = mlmc.giles_mlmc(_sampler(np.random.default_rng(0), a=1.0, s=0.0, x_var=False), [0.05], 10, 3, 12)
    assert len(res["levels"]) - 1 == 5


def test_bias_test_failing_at_the_last_level_is_reported():
    rng = np.random.default_rng(0)
    res = mlmc.giles_mlmc(_sampler(rng, a=1.0, s=0.0, x_var=False), [0.03], 10, 3, max_levels=5)
    step = res["step"]
    assert len(res["levels"]) == 5 and step.done
    assert not step.bias_ok and not step.converged and step.notes
    assert step.bias[0] == pytest.approx(2.0 ** -4, rel=1e-9) and step.bias[0] > 0.03 / math.sqrt(2)


def test_next_targets_extrapolates_a_new_level():
    """When a level is added, its target comes from V_{L+1} = V_L 2^-beta and C_{L+1} = C_L 2^gamma, at
    least N0; the targets of the other levels follow from the optimal formula with the new sum."""
    def stats(mean, var, cost, n):
        one = np.array([mean])
        return mlmc.LevelStats(n, one, np.array([var]), np.array([3.0]), one, np.array([var]), one * 0,
                               np.array([0.0]), cost)
    levels = [stats(1.0, 1.0, 1.0, 10_000), stats(0.5, 0.25, 4.0, 10_000), stats(0.25, 0.0625, 16.0, 10_000)]
    eps = 0.1
    step = mlmc.next_targets(levels, [10_000] * 3, [eps], max_levels=8, n_initial=7)
    # rates from levels 1, 2: alpha = 1, beta = 2, gamma = 2; bias 0.25 / 1 > eps/sqrt(2): add level 3
    assert step.alpha[0] == pytest.approx(1.0) and step.beta[0] == pytest.approx(2.0) and step.gamma == pytest.approx(2.0)
    assert step.added_level and not step.done
    V = np.array([1.0, 0.25, 0.0625, 0.015625])
    C = np.array([1.0, 4.0, 16.0, 64.0])
    expect = np.ceil(2.0 / eps ** 2 * np.sqrt(V / C) * np.sum(np.sqrt(V * C)))  # 800, 200, 50, 13
    assert step.optimal.tolist() == [800, 200, 50, max(13, 7)]
    assert step.targets.tolist() == [10_000, 10_000, 10_000, int(expect[3])]


# --------------------------------------------------------------------------------------------------
# Smoothed indicator
# --------------------------------------------------------------------------------------------------

def test_smooth_step_is_the_integral_of_the_biweight_kernel():
    u = np.linspace(-1.0, 1.0, 11)
    kernel = lambda x: 15.0 / 16.0 * (1.0 - x * x) ** 2  # noqa: E731
    ref = [integrate.quad(kernel, -1.0, x)[0] for x in u]
    assert np.allclose(mlmc.smooth_step(u), ref, atol=1e-14)
    assert mlmc.smooth_step([-5.0, 5.0]).tolist() == [0.0, 1.0]
    # order 2: zero first moment, so E[G((g - T)/delta)] = P[g > T] for g uniform around T
    first = integrate.quad(lambda x: x * kernel(x), -1.0, 1.0)[0]
    assert abs(first) < 1e-15


def test_smoothing_bias_for_a_linear_density():
    """g with density f(x) = 2x on [0, 1]: P[g > T] = 1 - T^2. E[G((g - T)/delta)] = int K(u) P[g > T +
    delta u] du = 1 - T^2 - delta^2 mu_2 with mu_2 = int u^2 K(u) du = 1/7 for the biweight (the survival
    function is quadratic, so the delta^2 term is the whole bias); for a uniform g the bias is zero."""
    T, delta = 0.5, 0.2
    val = integrate.quad(lambda x: 2 * x * mlmc.smoothed_exceedance(np.array([x]), [T], delta)[0, 0], 0, 1,
                         points=[T - delta, T + delta])[0]
    assert val == pytest.approx(1 - T ** 2 - delta ** 2 / 7.0, abs=1e-12)
    val = integrate.quad(lambda x: mlmc.smoothed_exceedance(np.array([x]), [T], delta)[0, 0], 0, 1,
                         points=[T - delta, T + delta])[0]
    assert val == pytest.approx(1 - T, abs=1e-12)
    assert mlmc.smoothed_exceedance(np.array([0.4, 0.6]), [0.5], 0).tolist() == [[0.0], [1.0]]


def test_exceedance_pairs_telescope_to_the_finest_smoothed_indicator():
    """With one common set of inputs on every level, sum_l mean(Y_l) equals the mean of level L's smoothed
    indicator (an identity); it fails if a correction used delta_l on both members."""
    rng = np.random.default_rng(11)
    x = rng.normal(600.0, 30.0, 5000)
    g = [x + 40.0 * 2.0 ** -l + rng.normal(0, 5.0 * 2.0 ** -l, x.size) for l in range(4)]
    T = [580.0, 600.0, 640.0]
    total = np.zeros(3)
    for l in range(4):
        fine, coarse = mlmc.exceedance_pair(g[l], g[l - 1] if l else None, T, l, 20.0, 1.0)
        total += (fine - (0 if coarse is None else coarse)).mean(axis=0)
    finest = mlmc.smoothed_exceedance(g[3], T, 20.0 * 2.0 ** -3).mean(axis=0)
    assert np.allclose(total, finest, rtol=0, atol=1e-12)
    assert mlmc.smoothing_width(3, 20.0, 1.0) == 2.5


# --------------------------------------------------------------------------------------------------
# Kurtosis and consistency checks
# --------------------------------------------------------------------------------------------------

def test_kurtosis_of_a_rare_bernoulli_correction_is_flagged():
    """A correction that is 1 with probability p, else 0, has kurtosis (1 - 3 p q) / (p q), q = 1 - p:
    about 500 at p = 0.002, far above the limit; a Gaussian's is 3."""
    rng = np.random.default_rng(5)
    p = 0.002
    y = (rng.random(500_000) < p).astype(float)[:, None]
    ph = y.mean()
    assert mlmc.kurtosis(y)[0] == pytest.approx((1 - 3 * ph * (1 - ph)) / (ph * (1 - ph)), rel=1e-9)
    assert mlmc.kurtosis(y)[0] > mlmc.KURTOSIS_LIMIT
    assert mlmc.kurtosis(rng.standard_normal((200_000, 1)))[0] == pytest.approx(3.0, abs=0.05)


def test_consistency_detects_a_coarse_member_with_another_law():
    """Coupled pairs whose coarse member is drawn with a shifted law (another bed model) break the
    telescoping identity: the check exceeds 1; the correct coupling stays below it."""
    rng = np.random.default_rng(9)
    good = _sampler(rng)
    levels = [mlmc.level_stats(*good(l, 0, 20_000)) for l in range(3)]
    assert np.all(mlmc.consistency(levels)[1:] < 1.0)
    f, c, w = good(2, 0, 20_000)
    levels[2] = mlmc.level_stats(f, c + 0.05, w)
    assert mlmc.consistency(levels)[2, 0] > 1.0
