"""Tests of the ensemble statistics (physics.md 6.4 and 9.11), and of the reference reductions of
tests/reference/timeseries.py against hand counts and closed forms."""
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.products import stats
from pipeline.products.stats import (
    bootstrap_mean_interval,
    ecdf,
    kde_grid,
    kde_pdf_cdf,
    ksdensity_bandwidth,
    reflected_kde_pdf_cdf,
    wilson_interval,
)
from reference.timeseries import exceedance_fraction, longest_time_above, residence_time

ROOT = Path(__file__).resolve().parents[1]


# --- bandwidth ---------------------------------------------------------------------------------------

def test_bandwidth_matlab_example():
    assert ksdensity_bandwidth([1, 3, 2, 5]) == pytest.approx(1.19013, abs=1e-5)


def test_bandwidth_scales_and_ignores_nan():
    x = np.array([1.0, 3.0, 2.0, 5.0])
    assert ksdensity_bandwidth(10 * x) == pytest.approx(10 * ksdensity_bandwidth(x), rel=1e-12)
    assert ksdensity_bandwidth(np.append(x, np.nan)) == ksdensity_bandwidth(x)


def test_bandwidth_fallbacks():
    # More than half identical: MAD = 0, so the standard deviation replaces MAD/0.6745.
    x = np.array([300.0] * 7 + [400.0, 500.0, 600.0])
    assert scipy.stats.median_abs_deviation(x) == 0
    assert ksdensity_bandwidth(x) == pytest.approx(np.std(x, ddof=1) * (4 / 30) ** 0.2, rel=1e-12)
    assert ksdensity_bandwidth([300.0] * 5) == 0.0
    assert ksdensity_bandwidth([42.0]) == 0.0
    assert math.isnan(ksdensity_bandwidth([]))
    with pytest.raises(ValueError):
        ksdensity_bandwidth([1.0, np.inf])


# --- Gaussian KDE --------------------------------------------------------------------------------------

def test_kde_cdf_of_normal_samples():
    x = np.random.default_rng(1).standard_normal(10_000)
    grid = np.linspace(-3, 3, 61)
    _, cdf = kde_pdf_cdf(x, grid)
    assert np.max(np.abs(cdf - scipy.stats.norm.cdf(grid))) < 0.02


def test_kde_pdf_integrates_to_one_and_cdf_is_its_integral():
    x = np.random.default_rng(2).gamma(2.0, size=500)
    grid = np.linspace(x.min() - 10, x.max() + 10, 4001)
    pdf, cdf = kde_pdf_cdf(x, grid)
    assert abs(np.trapezoid(pdf, grid) - 1) < 1e-3
    assert cdf[0] < 1e-6 and cdf[-1] > 1 - 1e-6
    assert np.all(np.diff(cdf) >= 0)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(grid))])
    assert np.max(np.abs(cumulative - cdf)) < 1e-4


def test_kde_hand_values():
    pdf, cdf = kde_pdf_cdf([0.0, 1.0], [0.0, 0.5], bandwidth=1.0)
    phi, Phi = scipy.stats.norm.pdf, scipy.stats.norm.cdf
    assert pdf == pytest.approx([(phi(0) + phi(-1)) / 2, phi(0.5)], rel=1e-14)
    assert cdf == pytest.approx([(0.5 + Phi(-1)) / 2, 0.5], rel=1e-14)
    # Default bandwidth is ksdensity's.
    x = [1.0, 3.0, 2.0, 5.0]
    assert np.allclose(kde_pdf_cdf(x, [2.0])[0], kde_pdf_cdf(x, [2.0], bandwidth=ksdensity_bandwidth(x))[0])


def test_kde_chunking_does_not_change_the_result(monkeypatch):
    x = np.random.default_rng(3).standard_normal(1000)
    grid = np.linspace(-4, 4, 100)
    whole = kde_pdf_cdf(x, grid)
    monkeypatch.setattr(stats, "_KDE_CHUNK_ELEMENTS", 700)  # 7 samples per chunk, last one partial
    chunked = kde_pdf_cdf(x, grid)
    for a, b in zip(whole, chunked):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-15)


def test_kde_keeps_grid_shape_and_handles_large_samples():
    x = np.random.default_rng(4).standard_normal(100_000)
    grid = np.linspace(-3, 3, 100).reshape(10, 10)
    pdf, cdf = kde_pdf_cdf(x, grid)
    assert pdf.shape == cdf.shape == (10, 10)
    assert np.max(np.abs(cdf - scipy.stats.norm.cdf(grid))) < 0.01


def test_kde_degenerate_cases():
    grid = np.array([299.0, 300.0, 301.0])
    pdf, cdf = kde_pdf_cdf([300.0] * 10, grid)  # bandwidth 0
    assert np.all(np.isnan(pdf))
    assert cdf.tolist() == [0.0, 1.0, 1.0]
    pdf, cdf = kde_pdf_cdf([1.0, 2.0, 2.0, 4.0], [0.0, 2.0, 3.0, 5.0], bandwidth=0.0)
    assert cdf.tolist() == [0.0, 0.75, 0.75, 1.0]
    pdf, cdf = kde_pdf_cdf([], grid)
    assert np.all(np.isnan(pdf)) and np.all(np.isnan(cdf))
    pdf, cdf = kde_pdf_cdf([np.nan, np.nan], grid)
    assert np.all(np.isnan(cdf))
    with pytest.raises(ValueError):
        kde_pdf_cdf([1.0, 2.0], grid, bandwidth=-1.0)


def test_kde_grid():
    x = np.array([1.0, 3.0, 2.0, 5.0])
    h = ksdensity_bandwidth(x)
    grid = kde_grid(x)
    assert grid.shape == (100,)
    assert grid[0] == pytest.approx(1 - 3 * h) and grid[-1] == pytest.approx(5 + 3 * h)
    assert np.all(np.diff(grid) > 0)
    assert kde_grid(x, points=7, positive=True)[0] == 0.0
    assert np.all(np.diff(kde_grid([300.0] * 5)) > 0)  # degenerate: still an increasing grid
    assert np.all(np.isnan(kde_grid([])))
    with pytest.raises(ValueError):
        kde_grid(x, points=1)


# --- reflected KDE -------------------------------------------------------------------------------------

def test_reflected_kde_of_exponential_samples():
    t = np.random.default_rng(5).exponential(1.0, size=5000)
    grid = np.linspace(0, 25, 1001)
    pdf, cdf = reflected_kde_pdf_cdf(t, grid)
    assert cdf[0] == 0.0
    assert cdf[-1] == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.diff(cdf) >= -1e-15)
    assert abs(np.trapezoid(pdf, grid) - 1) < 1e-3
    assert np.max(np.abs(cdf - scipy.stats.expon.cdf(grid))) < 0.02
    # Without reflection the estimate at the boundary would be about half of f(0) = 1.
    assert pdf[0] > 0.75
    unreflected, _ = kde_pdf_cdf(t, [0.0])
    assert unreflected[0] < 0.6


def test_reflected_kde_formula_and_negative_grid():
    h = 0.5
    phi, Phi = scipy.stats.norm.pdf, scipy.stats.norm.cdf
    pdf, cdf = reflected_kde_pdf_cdf([1.0, 2.0], [-1.0, 0.0, 1.5], bandwidth=h)
    expected_pdf = sum(phi((1.5 - ti) / h) + phi((1.5 + ti) / h) for ti in (1.0, 2.0)) / (2 * h)
    expected_cdf = np.mean([Phi((1.5 - ti) / h) - Phi((-1.5 - ti) / h) for ti in (1.0, 2.0)])
    assert pdf[0] == 0.0 and cdf[0] == 0.0 and cdf[1] == 0.0
    assert pdf[2] == pytest.approx(expected_pdf, rel=1e-13)
    assert cdf[2] == pytest.approx(expected_cdf, rel=1e-13)
    with pytest.raises(ValueError):
        reflected_kde_pdf_cdf([1.0, -0.1], [0.0])
    pdf, cdf = reflected_kde_pdf_cdf([2e-6] * 4, [-1e-6, 1e-6, 3e-6])
    assert pdf[0] == 0.0 and np.all(np.isnan(pdf[1:])) and cdf.tolist() == [0.0, 0.0, 1.0]


# --- exceedance and Wilson intervals -----------------------------------------------------------------

def test_exceedance_fraction():
    v = np.array([[600.0, 650.0, 700.0, np.nan], [100.0, 651.0, 650.0, 800.0]])
    assert exceedance_fraction(v, 650.0) == pytest.approx(3 / 7)  # strictly greater, NaN excluded
    assert exceedance_fraction(v, 650.0, axis=1).tolist() == pytest.approx([1 / 3, 2 / 4])
    assert math.isnan(exceedance_fraction([np.nan], 1.0))


@pytest.mark.parametrize("k,n", [(0, 1), (0, 10), (10, 10), (1, 600), (30, 600), (599, 600), (7, 13), (50, 100)])
@pytest.mark.parametrize("confidence", [0.95, 0.9, 0.99])
def test_wilson_matches_scipy_binomtest(k, n, confidence):
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    lo, hi = wilson_interval(k, n, confidence)
    assert isinstance(lo, float) and isinstance(hi, float)
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


@pytest.mark.parametrize("confidence", [0.5, 0.9, 0.95, 0.99, 0.999999])
def test_wilson_quantile_is_the_normal_ppf_to_the_bit(confidence):
    """wilson_interval takes z from scipy.special.ndtri (no scipy.stats import): the same bits as
    scipy.stats.norm.ppf, so the intervals are those of the formula with norm.ppf."""
    z = scipy.stats.norm.ppf(0.5 * (1.0 + confidence))
    k, n = np.array([0, 1, 7, 30, 599, 600]), 600
    p = k / n
    z2n = z * z / n
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * np.sqrt(p * (1.0 - p) / n + 0.25 * z2n / n) / (1.0 + z2n)
    lo, hi = wilson_interval(k, n, confidence)
    assert lo[1:].tobytes() == np.clip(centre - half, 0.0, 1.0)[1:].tobytes()
    assert hi[:-1].tobytes() == np.clip(centre + half, 0.0, 1.0)[:-1].tobytes()


def test_the_figure_modules_do_not_import_scipy_stats():
    """scipy.stats is imported where it is used (the KDE, the MAD, the bootstrap), not by importing
    pipeline.products.stats: a figure job, which needs only wilson_interval, does not load it."""
    code = ("import sys, pipeline.products.stats, pipeline.figures.paper; "
            "print(sorted(m for m in sys.modules if m == 'scipy.stats' or m.startswith('scipy.stats.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")})
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"


def test_wilson_vectorised():
    k = np.array([[0, 5, 0], [3, 10, 0]])
    n = np.array([10, 10, 0])
    lo, hi = wilson_interval(k, n)
    assert lo.shape == hi.shape == (2, 3)
    assert np.all(np.isnan(lo[:, 2])) and np.all(np.isnan(hi[:, 2]))
    for idx in [(0, 0), (0, 1), (1, 0), (1, 1)]:
        assert (lo[idx], hi[idx]) == pytest.approx(wilson_interval(int(k[idx]), int(n[idx[1]])))
    with pytest.raises(ValueError):
        wilson_interval(11, 10)
    with pytest.raises(ValueError):
        wilson_interval(-1, 10)
    with pytest.raises(ValueError):
        wilson_interval(1.5, 10)
    with pytest.raises(ValueError):
        wilson_interval(1, 10, confidence=1.0)


@pytest.mark.parametrize("p,n", [(0.05, 600), (0.3, 100)])
def test_wilson_coverage(p, n):
    k = np.random.default_rng(6).binomial(n, p, size=2000)
    lo, hi = wilson_interval(k, n)
    coverage = np.mean((lo <= p) & (p <= hi))
    assert 0.92 < coverage < 0.98


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 10_000), data=st.data())
def test_wilson_contains_estimate(n, data):
    k = data.draw(st.integers(0, n))
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


# --- bootstrap --------------------------------------------------------------------------------------------

def test_bootstrap_mean_interval():
    x = np.random.default_rng(7).normal(650.0, 30.0, size=200)
    lo, hi = bootstrap_mean_interval(x)
    assert lo < x.mean() < hi
    assert (lo, hi) == bootstrap_mean_interval(x)  # deterministic
    assert (lo, hi) != bootstrap_mean_interval(x, seed=1)
    # Close to the normal-theory interval.
    width = 2 * scipy.stats.norm.ppf(0.975) * x.std(ddof=1) / math.sqrt(x.size)
    assert hi - lo == pytest.approx(width, rel=0.2)
    lo90, hi90 = bootstrap_mean_interval(x, confidence=0.9)
    assert lo < lo90 < hi90 < hi


def test_bootstrap_is_percentile_method():
    # For right-skewed data the bootstrap distribution of the mean is right-skewed, so the percentile
    # interval reaches further above the mean than below (the "basic" interval does the opposite).
    x = np.random.default_rng(8).lognormal(0.0, 1.0, size=40)
    lo, hi = bootstrap_mean_interval(x, n_resamples=4000)
    assert hi - x.mean() > 1.1 * (x.mean() - lo)


def test_bootstrap_degenerate():
    assert bootstrap_mean_interval([300.0] * 10) == (300.0, 300.0)
    assert bootstrap_mean_interval([5.0]) == (5.0, 5.0)
    lo, hi = bootstrap_mean_interval([])
    assert math.isnan(lo) and math.isnan(hi)
    with pytest.raises(ValueError):
        bootstrap_mean_interval([1.0, 2.0], confidence=0.0)


# --- ecdf and residence time ------------------------------------------------------------------------------

def test_ecdf():
    assert ecdf([3.0, 1.0, 2.0, np.nan], [0.5, 1.0, 2.5, 3.0]).tolist() == [0.0, 1 / 3, 2 / 3, 1.0]


def _triangle(t, t0, width, base=300.0, peak=700.0):
    return base + (peak - base) * np.clip(1 - np.abs(t - t0) / width, 0, None)


def test_residence_time_of_triangular_pulse():
    # T rises linearly from 300 K to 700 K and back over 2 w; it is above 650 K for |t - t0| < w/8,
    # i.e. for exactly tau = w/4 (physics.md 9.11).
    dt = 1e-9
    t = np.arange(0, 34e-6, dt)
    width = 4e-6
    temperature = _triangle(t, 10e-6, width)
    exact = width / 4
    assert residence_time(temperature, dt, 650.0) == pytest.approx(exact, abs=2 * dt)
    assert longest_time_above(temperature, dt, 650.0) == pytest.approx(exact, abs=2 * dt)
    # Two pulses: the residence time adds both, the longest interval is the longer one.
    two = np.maximum(temperature, _triangle(t, 25e-6, 2 * width))
    assert residence_time(two, dt, 650.0) == pytest.approx(3 * exact, abs=4 * dt)
    assert longest_time_above(two, dt, 650.0) == pytest.approx(2 * exact, abs=2 * dt)
    # Per-step dt array and a (cells, time) batch along axis=1; never above gives 0.
    batch = np.stack([temperature, two, np.full_like(t, 300.0)])
    steps = np.full(t.size, dt)
    assert residence_time(batch, steps, 650.0, axis=1) == pytest.approx([exact, 3 * exact, 0.0], abs=4 * dt)
    assert longest_time_above(batch.T, steps, 650.0, axis=0) == pytest.approx(
        [exact, 2 * exact, 0.0], abs=2 * dt
    )


def test_residence_time_hand_case():
    values = [700.0, 700.0, 600.0, 700.0, np.nan, 700.0]
    dt = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0]
    assert residence_time(values, dt, 650.0) == 43.0
    assert longest_time_above(values, dt, 650.0) == 32.0
    with pytest.raises(ValueError):
        residence_time(values, [1.0, 2.0], 650.0)
    with pytest.raises(ValueError):
        residence_time(values, -1.0, 650.0)
