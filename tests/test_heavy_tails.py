"""Honest intervals for heavy-tailed ensemble means (physics.md 6.4, "Heavy tails and honest intervals";
pipeline.products.stats).

The coverage of the 95 % percentile-bootstrap interval of the mean is measured on Pareto samples
(P[X > x] = x^-a, x >= 1, mean a/(a - 1)), n = 600, 200 repetitions, at tail index a = 1.5 (infinite
variance) and a = 3.  The products mark an interval not reliable where the Hill tail index is below
stats.TAIL_INDEX_RELIABLE; this test checks that the rule flags the case where the coverage is below
90 % and passes the case where it is not (the coverages it measures are quoted in physics.md 6.4).
"""
import math

import numpy as np
import pytest

from pipeline.products import stats

N, REPS = 600, 200


def _pareto(rng, a):
    return rng.pareto(a, N) + 1.0


@pytest.mark.parametrize("a", [1.5, 3.0])
def test_bootstrap_coverage_and_the_reliability_rule(a):
    rng = np.random.default_rng(20190624)
    true = a / (a - 1.0)
    hits = flagged = 0
    for k in range(REPS):
        x = _pareto(rng, a)
        lo, hi = stats.bootstrap_mean_interval(x, seed=k)
        hits += lo <= true <= hi
        flagged += stats.hill_tail_index(x) < stats.TAIL_INDEX_RELIABLE
    coverage, flag_rate = hits / REPS, flagged / REPS
    print(f"tail index {a}: coverage of the 95 % percentile-bootstrap interval {coverage:.3f}, "
          f"flagged not reliable {flag_rate:.3f}")
    if a < 2:
        # the interval under-covers with an infinite variance, and the products say so
        assert coverage < 0.90 and flag_rate >= 0.9
    else:
        assert coverage >= 0.88 and flag_rate <= 0.05


def test_hill_estimate_recovers_the_tail_index():
    """Median Hill estimate (top 10 %) over repetitions within 10 % of the true index."""
    rng = np.random.default_rng(5)
    for a in (1.1, 1.5, 3.0):
        est = [stats.hill_tail_index(_pareto(rng, a)) for _ in range(100)]
        assert np.median(est) == pytest.approx(a, rel=0.1)


def test_hill_and_max_share_edge_cases():
    assert math.isnan(stats.hill_tail_index(np.r_[np.zeros(95), np.ones(5)]))  # under 10 % positive
    assert stats.hill_tail_index(np.full(50, 3.0)) == math.inf  # no tail
    assert stats.max_share([1.0, 1.0, 2.0]) == 0.5
    assert math.isnan(stats.max_share(np.zeros(4)))
    with pytest.raises(ValueError):
        stats.max_share([-1.0, 2.0])
