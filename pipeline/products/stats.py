"""Ensemble statistics of hot-spot temperatures and residence times (physics.md 6.4, 9.11).

- Gaussian kernel density estimates with MATLAB ``ksdensity``'s default bandwidth, for the point
  CDF/PDF of T_ps(x_h, t_h) (Fig. 6 left): :func:`ksdensity_bandwidth`, :func:`kde_grid`,
  :func:`kde_pdf_cdf`.
- The same KDE reflected at 0 for positive samples (residence times, Fig. 7):
  :func:`reflected_kde_pdf_cdf`.
- Wilson intervals of exceedance fractions (Fig. 6 right): :func:`wilson_interval`.
- A percentile-bootstrap interval of a mean: :func:`bootstrap_mean_interval`; for heavy tails the share of
  the largest sample (:func:`max_share`) and the Hill estimate of the tail index
  (:func:`hill_tail_index`), which decide whether that interval can be trusted (TAIL_INDEX_RELIABLE).

All functions take array-likes, ignore NaN samples (failed realizations are stored as NaN and are
excluded, physics.md 6.4) and never modify their input.

``scipy.stats`` is imported by the functions that use it, not by this module: its import costs 1-2 s (more
under load) in every process that imports this module, and the figure jobs need only
:func:`wilson_interval`, whose normal quantile is ``scipy.special.ndtri`` (what ``scipy.stats.norm.ppf`` computes).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "bootstrap_mean_interval",
    "ecdf",
    "hill_tail_index",
    "max_share",
    "kde_grid",
    "kde_pdf_cdf",
    "ksdensity_bandwidth",
    "reflected_kde_pdf_cdf",
    "wilson_interval",
]

#: Normal-reference constant of MATLAB's ksdensity: MAD/0.6745 estimates sigma for normal data.
_MAD_TO_SIGMA = 0.6745

#: Upper bound on (samples x grid points) evaluated at once by the KDE; bounds temporary memory to a
#: few tens of MB whatever the sample size.
_KDE_CHUNK_ELEMENTS = 1_000_000


def _finite_samples(samples) -> np.ndarray:
    """Flatten ``samples`` to float64 and drop NaN; reject infinities."""
    x = np.asarray(samples, dtype=np.float64).ravel()
    x = x[~np.isnan(x)]
    if np.isinf(x).any():
        raise ValueError("samples must not contain infinite values")
    return x


def _check_bandwidth(bandwidth, x: np.ndarray) -> float:
    if bandwidth is None:
        return ksdensity_bandwidth(x)
    h = float(bandwidth)
    if not math.isfinite(h) or h < 0:
        raise ValueError(f"bandwidth must be a non-negative finite number, got {bandwidth!r}")
    return h


def ksdensity_bandwidth(samples) -> float:
    """MATLAB ``ksdensity``'s default (normal-reference) Gaussian kernel bandwidth.

    h = (MAD / 0.6745) * (4 / (3 N))^(1/5), with MAD = median(|x - median(x)|) (physics.md 6.4;
    ``[1, 3, 2, 5]`` gives 1.19013). The MAD makes the rule robust to outliers.

    Fallbacks (documented choices, not MATLAB's): if the MAD is 0, which happens when more than half
    of the samples are identical (T_ps equals the core temperature in most cells), the sample standard
    deviation (ddof = 1) replaces MAD/0.6745 in the same rule; if that is 0 too (all samples equal, or
    a single sample) the bandwidth is 0.0, which :func:`kde_pdf_cdf` treats as the empirical CDF.

    Parameters
    ----------
    samples : array_like
        Samples, any shape (flattened). NaN values are ignored.

    Returns
    -------
    float
        The bandwidth, 0.0 for degenerate samples, NaN for no (non-NaN) samples.

    Raises
    ------
    ValueError
        If a sample is infinite.
    """
    import scipy.stats

    x = _finite_samples(samples)
    n = x.size
    if n == 0:
        return math.nan
    scale = float(scipy.stats.median_abs_deviation(x, scale=1.0)) / _MAD_TO_SIGMA
    if scale == 0.0:
        scale = float(np.std(x, ddof=1)) if n > 1 else 0.0
    if scale == 0.0:
        return 0.0
    return scale * (4.0 / (3.0 * n)) ** 0.2


def kde_grid(samples, points: int = 100, bandwidth: float | None = None, positive: bool = False) -> np.ndarray:
    """Evaluation grid in the manner of MATLAB ``ksdensity``: ``points`` equally spaced values.

    The grid spans [min(x) - 3h, max(x) + 3h], where the Gaussian kernel has decayed to about 1 % of
    its peak (the exact span is immaterial for the estimates, physics.md 6.4). With ``positive`` the
    lower end is clipped at 0 (for :func:`reflected_kde_pdf_cdf`). Degenerate cases: with h = 0 the
    padding is 5 % of the sample range, and if all samples are equal it is 1e-3 max(|x|, 1), so the
    grid is never a single repeated value. No samples give a grid of NaN.

    Parameters
    ----------
    samples : array_like
        Samples, any shape (flattened); NaN ignored.
    points : int, optional
        Number of grid points (>= 2). MATLAB's default is 100.
    bandwidth : float, optional
        Kernel bandwidth h; default :func:`ksdensity_bandwidth` of ``samples``.
    positive : bool, optional
        Clip the lower end at 0 (positive support).

    Returns
    -------
    numpy.ndarray
        Float64 array of shape (points,).
    """
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    x = _finite_samples(samples)
    if x.size == 0:
        return np.full(points, np.nan)
    h = _check_bandwidth(bandwidth, x)
    lo, hi = float(x.min()), float(x.max())
    pad = 3.0 * h
    if pad == 0.0:
        pad = 0.05 * (hi - lo) if hi > lo else 1e-3 * max(abs(hi), 1.0)
    start = lo - pad
    if positive:
        start = max(start, 0.0)
    return np.linspace(start, hi + pad, points)


def ecdf(samples, grid) -> np.ndarray:
    """Empirical (right-continuous) CDF of ``samples`` evaluated on ``grid``: fraction of samples <= g.

    Parameters
    ----------
    samples : array_like
        Samples, any shape (flattened); NaN ignored.
    grid : array_like
        Evaluation points, any shape.

    Returns
    -------
    numpy.ndarray
        Float64 array shaped like ``grid``; NaN everywhere if there are no samples.
    """
    x = np.sort(_finite_samples(samples))
    g = np.asarray(grid, dtype=np.float64)
    if x.size == 0:
        return np.full(g.shape, np.nan)
    return np.searchsorted(x, g, side="right") / x.size


def _kernel_sums(x: np.ndarray, g: np.ndarray, h: float, reflect: bool) -> tuple[np.ndarray, np.ndarray]:
    """Sums over samples of phi((g - x_i)/h) and Phi((g - x_i)/h) (plus reflected terms), chunked."""
    import scipy.stats

    pdf_sum = np.zeros(g.size)
    cdf_sum = np.zeros(g.size)
    chunk = max(1, _KDE_CHUNK_ELEMENTS // max(g.size, 1))
    for start in range(0, x.size, chunk):
        xc = x[start:start + chunk, None]
        z = (g[None, :] - xc) / h
        pdf_sum += scipy.stats.norm.pdf(z).sum(axis=0)
        cdf_sum += scipy.stats.norm.cdf(z).sum(axis=0)
        if reflect:
            # Mirror images -x_i: pdf adds phi((t + x_i)/h); CDF on [0, t] subtracts Phi((-t - x_i)/h).
            zr = (g[None, :] + xc) / h
            pdf_sum += scipy.stats.norm.pdf(zr).sum(axis=0)
            cdf_sum -= scipy.stats.norm.cdf(-zr).sum(axis=0)
    return pdf_sum, cdf_sum


def kde_pdf_cdf(samples, grid, bandwidth: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian-kernel density estimate and its CDF on ``grid``.

    f(g) = sum_i phi((g - x_i)/h) / (N h) and F(g) = mean_i Phi((g - x_i)/h) (physics.md 6.4), with
    phi, Phi the standard normal pdf and cdf (scipy.stats.norm). The sum is evaluated in chunks of
    samples, so memory stays bounded (about 1e6 kernel values at a time) for 1e5 samples.

    Degenerate cases (documented choices): bandwidth 0 (e.g. all samples equal) gives the empirical
    right-continuous step CDF (:func:`ecdf`, the h -> 0 limit except exactly at the samples) and a
    pdf of NaN (a sum of delta functions has no finite values); no (non-NaN) samples give NaN arrays.

    Parameters
    ----------
    samples : array_like
        Samples, any shape (flattened); NaN ignored.
    grid : array_like
        Evaluation points, any shape.
    bandwidth : float, optional
        Kernel bandwidth h >= 0; default :func:`ksdensity_bandwidth` of ``samples``.

    Returns
    -------
    pdf, cdf : numpy.ndarray
        Float64 arrays shaped like ``grid``.

    Raises
    ------
    ValueError
        If ``bandwidth`` is negative or not finite, or a sample is infinite.
    """
    x = _finite_samples(samples)
    g = np.asarray(grid, dtype=np.float64)
    if x.size == 0:
        return np.full(g.shape, np.nan), np.full(g.shape, np.nan)
    h = _check_bandwidth(bandwidth, x)
    if h == 0.0:
        return np.full(g.shape, np.nan), ecdf(x, g)
    pdf_sum, cdf_sum = _kernel_sums(x, g.ravel(), h, reflect=False)
    return (pdf_sum / (x.size * h)).reshape(g.shape), (cdf_sum / x.size).reshape(g.shape)


def reflected_kde_pdf_cdf(samples, grid, bandwidth: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian KDE with positive support by reflection at 0 (residence times, physics.md 6.4).

    For t >= 0: f(t) = sum_i [phi((t - t_i)/h) + phi((t + t_i)/h)] / (N h) and
    F(t) = mean_i [Phi((t - t_i)/h) - Phi((-t - t_i)/h)]; for t < 0, f = F = 0. Reflection keeps all
    the kernel mass on [0, inf) (F(0) = 0, F(inf) = 1) without the log transform MATLAB uses for
    ``'Support','positive'``. The default bandwidth is :func:`ksdensity_bandwidth` of the raw samples.

    Degenerate cases as in :func:`kde_pdf_cdf`: bandwidth 0 gives the empirical CDF (0 for t < 0) and
    a pdf of NaN for t >= 0 (0 for t < 0); no samples give NaN arrays.

    Parameters
    ----------
    samples : array_like
        Non-negative samples, any shape (flattened); NaN ignored. Zeros are kept: remove them first
        if, as for residence times, they mean "never above threshold".
    grid : array_like
        Evaluation points, any shape.
    bandwidth : float, optional
        Kernel bandwidth h >= 0; default :func:`ksdensity_bandwidth` of ``samples``.

    Returns
    -------
    pdf, cdf : numpy.ndarray
        Float64 arrays shaped like ``grid``.

    Raises
    ------
    ValueError
        If a sample is negative or infinite, or ``bandwidth`` is invalid.
    """
    x = _finite_samples(samples)
    g = np.asarray(grid, dtype=np.float64)
    if x.size == 0:
        return np.full(g.shape, np.nan), np.full(g.shape, np.nan)
    if (x < 0).any():
        raise ValueError("reflected_kde_pdf_cdf needs non-negative samples")
    h = _check_bandwidth(bandwidth, x)
    inside = g >= 0
    if h == 0.0:
        pdf = np.where(inside, np.nan, 0.0)
        return pdf, np.where(inside, ecdf(x, g), 0.0)
    pdf_sum, cdf_sum = _kernel_sums(x, g.ravel(), h, reflect=True)
    pdf = np.where(inside, (pdf_sum / (x.size * h)).reshape(g.shape), 0.0)
    # Clip round-off (the two Phi terms nearly cancel near t = 0).
    cdf = np.where(inside, np.clip(cdf_sum / x.size, 0.0, 1.0).reshape(g.shape), 0.0)
    return pdf, cdf


def wilson_interval(k, n, confidence: float = 0.95):
    """Wilson score interval for a binomial proportion k/n, vectorised over arrays.

    With p = k/n and z = Phi^-1((1 + confidence)/2):
    centre = (p + z^2/(2n)) / (1 + z^2/n),
    half = z sqrt(p(1 - p)/n + z^2/(4 n^2)) / (1 + z^2/n),
    interval = [centre - half, centre + half], clipped to [0, 1], with the exact end points 0 at
    k = 0 and 1 at k = n (the closed form misses them by round-off). Same as
    ``scipy.stats.binomtest(k, n).proportion_ci(method='wilson')``. Unlike the Wald interval it has
    close to nominal coverage for p near 0 (ignition probabilities of a few %).

    Parameters
    ----------
    k : int or array_like of int
        Number of successes, 0 <= k <= n.
    n : int or array_like of int
        Number of trials (>= 0), broadcast against ``k``. n == 0 gives NaN.
    confidence : float, optional
        Confidence level in (0, 1).

    Returns
    -------
    lo, hi : float or numpy.ndarray
        Interval bounds (floats for scalar input, arrays of the broadcast shape otherwise).

    Raises
    ------
    ValueError
        If ``confidence`` is not in (0, 1), or k, n are not integers with 0 <= k <= n.
    """
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    k_arr = np.asarray(k)
    n_arr = np.asarray(n)
    for name, arr in (("k", k_arr), ("n", n_arr)):
        if arr.dtype == bool or not (
            np.issubdtype(arr.dtype, np.integer)
            or (np.issubdtype(arr.dtype, np.floating) and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr)))
        ):
            raise ValueError(f"{name} must be integer-valued, got {arr!r}")
    k_arr, n_arr = np.broadcast_arrays(k_arr.astype(np.float64), n_arr.astype(np.float64))
    if np.any(k_arr < 0) or np.any(k_arr > n_arr):
        raise ValueError("wilson_interval needs 0 <= k <= n")
    from scipy.special import ndtri  # = scipy.stats.norm.ppf, without importing scipy.stats

    z = ndtri(0.5 * (1.0 + float(confidence)))
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k_arr / n_arr
        z2n = z * z / n_arr
        denom = 1.0 + z2n
        centre = (p + 0.5 * z2n) / denom
        half = z * np.sqrt(p * (1.0 - p) / n_arr + 0.25 * z2n / n_arr) / denom
        # Exact end points at k = 0 and k = n (the closed form is off by round-off there).
        lo = np.where(k_arr == 0, 0.0, np.clip(centre - half, 0.0, 1.0))
        hi = np.where(k_arr == n_arr, 1.0, np.clip(centre + half, 0.0, 1.0))
    lo = np.where(n_arr > 0, lo, np.nan)
    hi = np.where(n_arr > 0, hi, np.nan)
    if lo.ndim == 0:
        return float(lo), float(hi)
    return lo, hi


def bootstrap_mean_interval(samples, confidence: float = 0.95, n_resamples: int = 1000, seed: int = 0):
    """Percentile-bootstrap confidence interval of the mean of a 1-D sample.

    Uses ``scipy.stats.bootstrap`` (method ``'percentile'``) with a generator seeded by ``seed``, so
    the result is deterministic. Degenerate samples (fewer than 2 values, or all equal) have a
    zero-width interval and return (mean, mean); no samples return (NaN, NaN).

    Parameters
    ----------
    samples : array_like
        Samples (flattened); NaN ignored.
    confidence : float, optional
        Confidence level in (0, 1).
    n_resamples : int, optional
        Number of bootstrap resamples (positive).
    seed : int, optional
        Seed of the resampling generator.

    Returns
    -------
    lo, hi : float
        Interval bounds.
    """
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer, got {n_resamples!r}")
    x = _finite_samples(samples)
    if x.size == 0:
        return math.nan, math.nan
    mean = float(np.mean(x))
    if x.size < 2 or np.all(x == x[0]):
        return mean, mean
    import scipy.stats

    result = scipy.stats.bootstrap(
        (x,),
        np.mean,
        n_resamples=int(n_resamples),
        confidence_level=float(confidence),
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


#: Fraction of the sample, its largest values, that the Hill estimator uses.
HILL_FRACTION = 0.1
#: Below this tail index the percentile-bootstrap 95 % interval of a mean is not reliable.  Measured
#: (tests/test_heavy_tails.py: Pareto samples, n = 600, 200 repetitions): coverage 0.72-0.78 at tail index
#: 1.5, 0.90-0.93 at 3; BCa reached 0.80 at 1.5: no bootstrap variant reaches 0.90 with an infinite variance.
TAIL_INDEX_RELIABLE = 2.0


def hill_tail_index(samples, fraction: float = HILL_FRACTION) -> float:
    """Hill estimate of the tail index alpha (P[X > x] ~ x^-alpha) from the k = ceil(fraction n) largest
    values: 1/alpha = mean_{i <= k} ln(X_(i)/X_(k+1)), X_(1) >= X_(2) >= ... (Hill 1975).

    Only positive samples have a logarithm; if fewer than k + 1 of the n samples are positive (the mean is
    carried by fewer than ``fraction`` of them) the index is not estimated: NaN.  A sample whose top k + 1
    values are all equal (no tail) returns inf.
    """
    x = _finite_samples(samples)
    n = x.size
    k = int(math.ceil(fraction * n))
    if n < 2 or k < 1:
        return math.nan
    top = np.sort(x)[::-1][: k + 1]
    if top[-1] <= 0.0:
        return math.nan
    m = float(np.mean(np.log(top[:k] / top[k])))
    return math.inf if m == 0.0 else 1.0 / m


def max_share(samples) -> float:
    """Share of the sum carried by the largest sample, max(x)/sum(x) (x >= 0); NaN when the sum is 0."""
    x = _finite_samples(samples)
    if x.size == 0:
        return math.nan
    if (x < 0).any():
        raise ValueError("max_share needs non-negative samples")
    total = float(x.sum())
    return float(x.max()) / total if total > 0 else math.nan
