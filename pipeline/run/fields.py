"""Random initial porosity fields alpha_s(x) for the Monte Carlo study.

Two kinds of bed (physics.md 6.2):

**Per-cell fields** (``porosity.field.grain_size: null``, the ``paper`` study): one value per solver cell,
so the bed depends on ``grid.cells``. Per realization the solid volume fraction of every cell is drawn from
N(mean, sigma^2), truncated to ``bounds`` by rejection (the decision of 6.2; the original code clipped
samples >= 1 to 0.98 instead). Two correlated extensions sample the point covariance at the cell centres
(exponential covariance as a stationary AR(1) process, Gaussian covariance by Cholesky factorisation).
:func:`sample_porosity`, seeded by :func:`realization_rng` from ``(seed, sigma_index, realization)``.

**Physical fields** (``porosity.field.grain_size`` in m): the bed is a row of grains of that length
starting at the piston face x = 0, independent of the solver grid. Each grain holds one value: an
independent truncated normal (``white_noise``), or the exact average over the grain of a stationary
Gaussian field with covariance sigma^2 exp(-|r|/l) (``exponential``) or sigma^2 exp(-r^2/l^2)
(``gaussian``), l = ``correlation_length`` in m. Truncation acts on the grain values (per grain for white
noise, the whole bed redrawn for the correlated types), so every grid sees the same truncated bed. A solver
cell takes the exact average of the bed over the cell (:func:`cell_averages`): a cell inside one grain
takes that grain's value; a cell that is a union of whole grains takes the exact average of the continuum
field over the cell, whose covariance between two cells is the double integral of the covariance over
them. A realization is seeded by ``(seed, sigma value, realization)`` alone (:func:`bed_rng`), so it is the
same bed whatever the grid, the chunking or the sigma list. :func:`sample_field` (cell averages on one or
several grids) and :func:`sample_bed` (the grains) are the public entry points.

Random numbers come from one generator per realization, so a field does not depend on the chunk it is
computed in, the number of workers or the order in which chunks run.
"""
from __future__ import annotations

import functools
import math
import numbers
import struct
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

# the field types of the config contract, and the limits of a physical bed that the config validates
from ..config import FIELD_TYPES, GAUSSIAN_MAX_LENGTH_RATIO, MAX_GRAINS

__all__ = ["FIELD_TYPES", "MAX_ATTEMPTS", "realization_rng", "sample_porosity", "porosity_from_normals",
           "BED_TAG", "Bed", "bed_rng", "grain_count", "normals_per_bed", "grains_from_normals", "sample_grains",
           "cell_averages", "sample_bed", "sample_field", "field_normals", "describe_bed"]

#: Default cap on resampling attempts (rounds of per-cell redraws for white noise, whole-field redraws
#: for correlated fields) before :func:`sample_porosity` gives up.
MAX_ATTEMPTS = 10_000

#: Relative diagonal jitter of the Gaussian-covariance Cholesky factorisation (physics.md 6.2).
_CHOLESKY_JITTER = 1e-10


def _is_int(value) -> bool:
    """True for Python/numpy integers, excluding ``bool``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _is_real(value) -> bool:
    """True for finite real scalars, excluding ``bool``."""
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, (bool, np.bool_))
        and math.isfinite(float(value))
    )


def realization_rng(seed: int, sigma_index: int, realization: int) -> np.random.Generator:
    """Return the random generator of one realization.

    The generator is ``Generator(PCG64(SeedSequence(seed, spawn_key=(sigma_index, realization))))``
    (design.md 6). A ``SeedSequence`` with a spawn key is the same object that
    ``SeedSequence(seed).spawn`` would produce for a tree of children, so the streams of different
    ``(sigma_index, realization)`` pairs are statistically independent, and each realization's stream
    can be recreated on its own: results do not depend on chunking or task order.

    Parameters
    ----------
    seed : int
        Base seed of the study (non-negative).
    sigma_index : int
        Index of the porosity standard deviation in the study's sigma list (non-negative).
    realization : int
        Global realization index within that sigma (non-negative), not the index inside a chunk.

    Returns
    -------
    numpy.random.Generator
        A fresh PCG64 generator.

    Raises
    ------
    ValueError
        If an argument is not a non-negative integer.
    """
    for name, value in (("seed", seed), ("sigma_index", sigma_index), ("realization", realization)):
        if not _is_int(value) or value < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    sequence = np.random.SeedSequence(int(seed), spawn_key=(int(sigma_index), int(realization)))
    return np.random.Generator(np.random.PCG64(sequence))


@functools.lru_cache(maxsize=32)
def _gaussian_cholesky(cells: int, dx: float, correlation_length: float) -> np.ndarray:
    """Lower Cholesky factor of the unit-variance Gaussian correlation matrix exp(-r^2/l^2) + jitter I.

    The factor of sigma^2 (R + 1e-10 I) is sigma times this factor, so one cached factor serves every
    sigma. The returned array is read-only because it is shared between calls.
    """
    r = dx * np.arange(cells, dtype=np.float64)
    lag = r[:, None] - r[None, :]
    corr = np.exp(-((lag / correlation_length) ** 2))
    corr[np.diag_indices(cells)] += _CHOLESKY_JITTER
    import scipy.linalg  # imported where needed: scipy.linalg/.signal cost ~1 s of every chunk job's start

    try:
        factor = scipy.linalg.cholesky(corr, lower=True, check_finite=False)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - needs correlation_length >> cells*dx
        raise ValueError(
            f"Gaussian covariance is not positive definite with jitter {_CHOLESKY_JITTER:g} "
            f"(cells={cells}, dx={dx:g}, correlation_length={correlation_length:g}); "
            "use a shorter correlation_length or the exponential field"
        ) from exc
    factor.setflags(write=False)
    return factor


def _draw_field(rng, field_type, cells, dx, mean, sigma, correlation_length):
    """One untruncated field of ``cells`` values (consumes exactly ``cells`` standard normals)."""
    xi = rng.standard_normal(cells)
    if field_type == "white_noise":
        return mean + sigma * xi
    if field_type == "exponential":
        # Stationary AR(1): d_0 = s xi_0, d_{i+1} = phi d_i + s sqrt(1 - phi^2) xi_{i+1}; the linear
        # recursion is applied by lfilter (exactly the recursion above, without a Python loop).
        phi = math.exp(-dx / correlation_length)
        innovations = sigma * math.sqrt(1.0 - phi * phi) * xi
        innovations[0] = sigma * xi[0]
        import scipy.signal

        return mean + scipy.signal.lfilter([1.0], [1.0, -phi], innovations)
    factor = _gaussian_cholesky(cells, float(dx), float(correlation_length))
    return mean + sigma * (factor @ xi)


def sample_porosity(
    rng: np.random.Generator,
    cells: int,
    dx: float,
    mean: float,
    sigma: float,
    field_type: str = "white_noise",
    correlation_length: float | None = None,
    bounds: tuple[float, float] = (0.55, 0.99),
    *,
    max_attempts: int = MAX_ATTEMPTS,
) -> tuple[np.ndarray, int]:
    """Sample one random initial solid volume fraction field alpha_s(x_i), truncated to ``bounds``.

    Field types (physics.md 6.2):

    ``white_noise``
        Paper eq. 5: i.i.d. alpha_s(x_i) ~ N(mean, sigma^2) per cell.
    ``exponential``
        Stationary Gaussian field with covariance sigma^2 exp(-|r|/l), sampled exactly as the AR(1)
        process a_0 ~ N(mean, sigma^2), a_{i+1} - mean = phi (a_i - mean) + sigma sqrt(1 - phi^2) xi_i,
        phi = exp(-dx/l); cell centres are dx apart.
    ``gaussian``
        Stationary Gaussian field with covariance sigma^2 exp(-r^2/l^2), sampled as mean + L xi where
        L L^T = covariance + 1e-10 sigma^2 I (Cholesky with a small jitter, since this covariance is
        numerically singular for l of a few dx). The factor is cached per (cells, dx, l).

    Truncation is by rejection (not clipping), so the accepted values follow the truncated
    distribution. A value is inside when ``bounds[0] <= a <= bounds[1]``.

    - White noise: each offending cell is redrawn independently until it is inside; every redraw of
      one cell counts as one rejection. The result is exactly i.i.d. truncated normal. The expected
      number of rejections is ``cells * q / (1 - q)`` with q = P(outside).
    - Correlated fields: the whole field is redrawn whenever any cell is outside (one rejection per
      redrawn field), so the accepted field follows the Gaussian field conditioned on lying in the
      box and its correlation structure is not distorted by per-cell redraws.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of random numbers, normally from :func:`realization_rng`. Each draw consumes ``cells``
        standard normals (white noise redraws consume one per offending cell).
    cells : int
        Number of cells (positive).
    dx : float
        Cell size in m (positive). Only used by the correlated fields.
    mean : float
        Mean of the untruncated distribution; must lie strictly inside ``bounds``.
    sigma : float
        Standard deviation of the untruncated distribution (non-negative). ``sigma == 0`` returns the
        uniform field ``mean`` with 0 rejections and consumes no random numbers.
    field_type : {'white_noise', 'exponential', 'gaussian'}, optional
        Covariance model, see above.
    correlation_length : float or None, optional
        Correlation length l in m; required (positive) for the correlated fields and ignored for
        white noise.
    bounds : tuple of float, optional
        Truncation interval (lo, hi) with 0 <= lo < hi <= 1. Default (0.55, 0.99), physics.md 6.2.
    max_attempts : int, optional
        Keyword only. Maximum number of redraw rounds (white noise) or redrawn fields (correlated)
        before giving up. Default :data:`MAX_ATTEMPTS` (10000).

    Returns
    -------
    alpha_s : numpy.ndarray
        Float64 array of shape (cells,), every value inside ``bounds``.
    rejections : int
        Number of rejected draws (cells for white noise, fields for correlated types).

    Raises
    ------
    ValueError
        On an invalid argument, or when no accepted field is found within ``max_attempts``.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if not _is_int(cells) or cells < 1:
        raise ValueError(f"cells must be a positive integer, got {cells!r}")
    if not _is_real(dx) or dx <= 0:
        raise ValueError(f"dx must be a positive finite number, got {dx!r}")
    if not _is_real(sigma) or sigma < 0:
        raise ValueError(f"sigma must be a non-negative finite number, got {sigma!r}")
    if field_type not in FIELD_TYPES:
        raise ValueError(f"field_type must be one of {FIELD_TYPES}, got {field_type!r}")
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be a pair (lo, hi), got {bounds!r}") from None
    if not (_is_real(lo) and _is_real(hi) and 0.0 <= lo < hi <= 1.0):
        raise ValueError(f"bounds must satisfy 0 <= lo < hi <= 1, got {bounds!r}")
    if not _is_real(mean) or not lo < mean < hi:
        raise ValueError(f"mean must be a finite number strictly inside bounds {bounds!r}, got {mean!r}")
    if field_type != "white_noise":
        if correlation_length is None or not _is_real(correlation_length) or correlation_length <= 0:
            raise ValueError(
                f"correlation_length must be a positive finite number for field_type {field_type!r}, "
                f"got {correlation_length!r}"
            )
    if not _is_int(max_attempts) or max_attempts < 1:
        raise ValueError(f"max_attempts must be a positive integer, got {max_attempts!r}")

    cells = int(cells)
    mean, sigma, lo, hi = float(mean), float(sigma), float(lo), float(hi)
    if sigma == 0.0:
        return np.full(cells, mean, dtype=np.float64), 0

    def failure(what: str) -> ValueError:
        return ValueError(
            f"no {what} inside bounds ({lo:g}, {hi:g}) after {max_attempts} attempts "
            f"(field_type={field_type!r}, cells={cells}, mean={mean:g}, sigma={sigma:g}, "
            f"correlation_length={correlation_length!r}); widen the bounds or reduce sigma"
        )

    if field_type == "white_noise":
        alpha_s = mean + sigma * rng.standard_normal(cells)
        rejections = 0
        bad = np.flatnonzero((alpha_s < lo) | (alpha_s > hi))
        rounds = 0
        while bad.size:
            if rounds == max_attempts:
                raise failure("cell value")
            rounds += 1
            rejections += bad.size
            redraw = mean + sigma * rng.standard_normal(bad.size)
            alpha_s[bad] = redraw
            bad = bad[(redraw < lo) | (redraw > hi)]
        return alpha_s, int(rejections)

    for rejections in range(max_attempts + 1):
        alpha_s = _draw_field(rng, field_type, cells, float(dx), mean, sigma, float(correlation_length))
        if np.all((alpha_s >= lo) & (alpha_s <= hi)):
            return np.ascontiguousarray(alpha_s, dtype=np.float64), rejections
    raise failure("field")


def _truncated_normal_from(z, mean, sigma, lo, hi):
    """mean + sigma F^-1(Phi(z)), F the standard normal truncated to ((lo - mean)/sigma, (hi - mean)/sigma):
    i.i.d. truncated normals for z ~ N(0, I); the upper half by the survival function (both tails exact)."""
    from scipy.special import ndtr
    from scipy.stats import truncnorm

    a, b = (lo - mean) / sigma, (hi - mean) / sigma
    x = np.empty_like(z)
    neg = z <= 0.0
    x[neg] = truncnorm.ppf(ndtr(z[neg]), a, b)
    x[~neg] = truncnorm.isf(ndtr(-z[~neg]), a, b)
    return np.clip(mean + sigma * x, lo, hi)  # clip: round-off at the bounds only


def porosity_from_normals(z, mean, sigma, field_type="white_noise", correlation_length=None, dx=1.0,
                          bounds=(0.55, 0.99), *, grain_size=None, length=None, cells=None):
    """Map standard-normal vectors z (m, n) to alpha_s fields (m, cells) with the law of the plain sampler
    (used by subset simulation, which needs the field as a function of a standard-normal input).

    With ``grain_size`` (m; a physical bed, then ``length`` and ``cells`` are required and ``dx`` is
    unused) z holds the :func:`normals_per_bed` normals of the grains, mapped by :func:`grains_from_normals`
    (the law of :func:`sample_grains`) and averaged over the cells by :func:`cell_averages`: the law of
    :func:`sample_field`. Without it, n = cells and the law is that of the per-cell :func:`sample_porosity`.
    In both cases (on the grains of a physical bed, on the cells otherwise):

    - White noise: the inverse-CDF map of the truncated normal marginal, alpha_s = mean + sigma
      F^{-1}(Phi(z)) with F the standard normal truncated to ((lo - mean)/sigma, (hi - mean)/sigma). For
      z ~ N(0, I) the cells are i.i.d. truncated normal: exactly the law of the per-cell rejection of
      :func:`sample_porosity`. Every field is inside the bounds (``inside`` is all True). The upper half
      uses the survival function, so both tails keep their precision.
    - Exponential / Gaussian covariance: the untruncated Gaussian field (the same AR(1) recursion or
      Cholesky factor as :func:`sample_porosity`) and a flag ``inside`` telling whether every cell lies
      in the bounds. The rejection sampler's law is this field conditioned on ``inside``; a caller
      treats truncation as part of the event, P[E | inside] = P[E and inside] / P[inside].

    Returns
    -------
    alpha_s : ndarray (m, cells)
    inside : ndarray of bool (m,)
    """
    if grain_size is not None:
        if length is None or cells is None:
            raise ValueError("porosity_from_normals: a physical bed (grain_size) needs length and cells")
        grains, inside = grains_from_normals(z, mean, sigma, field_type, grain_size, correlation_length, length,
                                             bounds)
        return cell_averages(grains, grain_size, length, cells), inside
    z = np.atleast_2d(np.asarray(z, dtype=np.float64))
    lo, hi = (float(b) for b in bounds)
    mean, sigma = float(mean), float(sigma)
    if sigma == 0.0:
        return np.full(z.shape, mean), np.ones(z.shape[0], dtype=bool)
    if field_type == "white_noise":
        return _truncated_normal_from(z, mean, sigma, lo, hi), np.ones(z.shape[0], dtype=bool)
    if field_type == "exponential":
        import scipy.signal

        phi = math.exp(-float(dx) / float(correlation_length))
        innovations = sigma * math.sqrt(1.0 - phi * phi) * z
        innovations[:, 0] = sigma * z[:, 0]
        alpha = mean + scipy.signal.lfilter([1.0], [1.0, -phi], innovations, axis=1)
    elif field_type == "gaussian":
        factor = _gaussian_cholesky(z.shape[1], float(dx), float(correlation_length))
        alpha = mean + sigma * (z @ factor.T)
    else:
        raise ValueError(f"field_type must be one of {FIELD_TYPES}, got {field_type!r}")
    inside = np.all((alpha >= lo) & (alpha <= hi), axis=1)
    return alpha, inside


# ----------------------------------------------------------------------------------------------------
# Physical beds: grains of a length in metres, independent of the solver grid (physics.md 6.2)
# ----------------------------------------------------------------------------------------------------

#: First spawn-key entry of a physical bed's stream: keys (BED_TAG, sigma bits, realization) have three
#: entries, the per-cell keys (sigma_index, realization) two, the subset-simulation keys four.
BED_TAG = 0xBED

#: Largest fine lattice (cells per row) of the dyadic averaging path of :func:`cell_averages`.
_MAX_FINE = 1 << 22
#: Gaussian covariance: the circulant embedding wraps at no fewer than this many correlation lengths, so the
#: lags it reflects carry a correlation below exp(-64) ~ 2e-28.
_GAUSSIAN_WRAP = 8.0
#: Negative eigenvalues of the circulant embedding accepted as round-off (relative to the largest), then 0.
_EMBEDDING_TOLERANCE = 1e-9


def _check_nonneg_int(name, value):
    if not _is_int(value) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")


def _check_sigma(sigma):
    if not _is_real(sigma) or sigma < 0:
        raise ValueError(f"sigma must be a non-negative finite number, got {sigma!r}")


def bed_rng(seed: int, sigma: float, realization: int) -> np.random.Generator:
    """The generator of one physical bed: ``PCG64(SeedSequence(seed, spawn_key=(BED_TAG, bits, realization)))``
    with ``bits`` the IEEE-754 bits of ``float(sigma)`` as an integer.

    Keyed by the sigma *value*, not its index in the study's list: realization r at sigma = 0.03 is the same
    bed whatever other sigma values the study runs, and in every study with the same seed.

    Raises
    ------
    ValueError
        If seed or realization is not a non-negative integer or sigma not a non-negative finite number.
    """
    _check_nonneg_int("seed", seed)
    _check_nonneg_int("realization", realization)
    _check_sigma(sigma)
    bits = int.from_bytes(struct.pack(">d", float(sigma)), "big")
    sequence = np.random.SeedSequence(int(seed), spawn_key=(BED_TAG, bits, int(realization)))
    return np.random.Generator(np.random.PCG64(sequence))


def _decimal(x: float) -> Fraction:
    """A length as the exact rational of its shortest decimal form (1e-4 m is 1/10000 m exactly, not the
    binary double next to it), so that grain and cell edges that coincide on paper coincide here."""
    return Fraction(repr(float(x)))


@functools.lru_cache(maxsize=64)
def _grain_ratio(grain_size: float, length: float) -> tuple[int, int]:
    """(p, q) with grain_size / length = p / q exactly (lowest terms)."""
    r = _decimal(grain_size) / _decimal(length)
    return r.numerator, r.denominator


def _check_lengths(grain_size, length):
    for name, value in (("grain_size", grain_size), ("length", length)):
        if not _is_real(value) or value <= 0:
            raise ValueError(f"{name} must be a positive finite number (m), got {value!r}")
    if grain_count(grain_size, length) > MAX_GRAINS:
        raise ValueError(f"grain_size {grain_size!r} m gives more than {MAX_GRAINS} grains in length {length!r} m")


def grain_count(grain_size: float, length: float) -> int:
    """Number of grains K = ceil(length / grain_size) (exact rational arithmetic, :func:`_decimal`): grain k
    covers [k g, (k + 1) g); the last one may reach beyond x = length, where the bed ends."""
    p, q = _grain_ratio(float(grain_size), float(length))
    return -(-q // p)


def _ar1_scan(u, phi):
    """x_0 = u_0, x_{k+1} = phi x_k + u_{k+1} along the last axis, in log2(n) vectorised doubling steps
    (x_k = sum_j phi^(k-j) u_j; the same sums as the recursion, in another order: round-off only)."""
    x = np.array(u, dtype=np.float64)
    d = 1
    while d < x.shape[-1]:
        x[..., d:] = x[..., d:] + phi ** d * x[..., :-d]
        d *= 2
    return x


def _exponential_grains(z, n_grains, b):
    """Grain averages (m, K) of the unit-variance field with correlation exp(-|r|/l), b = g/l, from z (m, 2K+1).

    Exact (to round-off): the point values X_k at the grain edges form the AR(1) chain of the Markov field,
    X_{k+1} = phi X_k + sqrt(1 - phi^2) z1_k, and given X_k the grain average Y_k and X_{k+1} are jointly
    Gaussian: Y_k = beta X_k + c1 z1_k + c2 z2_k, with beta = (1 - phi)/b = Cov(X_k, Y_k) = Cov(X_{k+1}, Y_k),
    v = 2 (b - 1 + phi)/b^2 = Var(Y_k), c1 = beta (1 - phi)/sqrt(1 - phi^2) (the covariance of Y_k and
    X_{k+1} given X_k) and c2^2 = v - beta^2 - c1^2; given X_{k+1} the rest of the bed is independent of
    (X_k, Y_k). z[:, 0] gives X_0, z[:, 1:K+1] the z1_k, z[:, K+1:] the z2_k.
    """
    K = n_grains
    e = -math.expm1(-b)  # 1 - phi, without cancellation for small b
    phi = 1.0 - e
    beta = e / b
    v = 2.0 * (b - e) / (b * b)
    c1 = beta * math.sqrt(e / (2.0 - e))  # (1 - phi)/sqrt(1 - phi^2) = sqrt((1 - phi)/(1 + phi))
    c2 = math.sqrt(max(0.0, v - beta * beta - c1 * c1))
    innovations = np.empty((z.shape[0], K + 1))
    innovations[:, 0] = z[:, 0]
    innovations[:, 1:] = math.sqrt(e * (2.0 - e)) * z[:, 1:K + 1]  # sqrt(1 - phi^2)
    edges = _ar1_scan(innovations, phi)
    return beta * edges[:, :K] + c1 * z[:, 1:K + 1] + c2 * z[:, K + 1:2 * K + 1]


def gaussian_grain_correlation(lags, b):
    """Correlation of the averages over two grains ``lags`` grains apart of the unit-variance field with
    correlation exp(-r^2/l^2), b = g/l: (1/b^2) [eta((m+1) b) - 2 eta(m b) + eta((m-1) b)], eta the second
    antiderivative of exp(-u^2). For m >= 1 the linear part (sqrt(pi)/2) u of eta, whose second difference
    is 0, is left out, eta(u) -> exp(-u^2)/2 - (sqrt(pi)/2) u erfc(u), so far lags are not the difference of
    large numbers; at m = 0 it is (sqrt(pi) b erf(b) + expm1(-b^2))/b^2."""
    from scipy.special import erf, erfc

    m = np.abs(np.asarray(lags, dtype=np.float64))

    def eta(u):
        return 0.5 * np.exp(-u * u) - 0.5 * math.sqrt(math.pi) * u * erfc(u)

    with np.errstate(invalid="ignore"):
        out = (eta((m + 1.0) * b) - 2.0 * eta(m * b) + eta(np.abs(m - 1.0) * b)) / (b * b)
    zero = (math.sqrt(math.pi) * b * float(erf(b)) + math.expm1(-b * b)) / (b * b)
    return np.where(m == 0.0, zero, out)


@functools.lru_cache(maxsize=16)
def _gaussian_embedding(n_grains: int, b: float) -> tuple[int, np.ndarray]:
    """(M, scale): the circulant embedding (period M grains, a power of two) of the grain-average
    correlations, and sqrt(M lambda_k / 2) (sqrt(M lambda_k) at k = 0 and M/2), lambda its eigenvalues.

    M/2 >= max(K, 8 l/g) lags: the embedding holds every lag of the bed, and the lags it reflects carry a
    correlation below exp(-64). Negative eigenvalues above round-off raise ValueError; those of round-off
    size (relative 1e-9) are set to 0. Read-only, shared between calls."""
    half = max(n_grains, math.ceil(_GAUSSIAN_WRAP / b))
    M = 1 << math.ceil(math.log2(2 * half))
    r = gaussian_grain_correlation(np.arange(M // 2 + 1), b)
    lam = np.fft.rfft(np.concatenate([r, r[-2:0:-1]])).real
    if lam.min() < -_EMBEDDING_TOLERANCE * lam.max():  # pragma: no cover - not met for the admissible l/g
        raise ValueError(f"the circulant embedding of the Gaussian grain covariance is not positive "
                         f"semi-definite (min eigenvalue {lam.min():.3g}, max {lam.max():.3g})")
    scale = np.sqrt(np.clip(lam, 0.0, None) * (M / 2.0))
    scale[[0, -1]] *= math.sqrt(2.0)
    scale.setflags(write=False)
    return M, scale


def _gaussian_grains(z, n_grains, b):
    """Grain averages (m, K) of the unit-variance field with correlation exp(-r^2/l^2), b = g/l, from z (m, M):
    the first K values of a stationary M-periodic Gaussian sequence with the circulant covariance, by a real
    inverse FFT (exact for the lags 0..K-1: Dietrich & Newsam 1997). z[:, :M/2+1] are the cosine and
    z[:, M/2+1:] the sine coefficients of the wave numbers 1..M/2-1."""
    M, scale = _gaussian_embedding(n_grains, b)
    h = M // 2
    Y = np.zeros((z.shape[0], h + 1), dtype=np.complex128)
    Y.real = scale * z[:, :h + 1]
    Y.imag[:, 1:h] = -scale[1:h] * z[:, h + 1:]
    return np.fft.irfft(Y, n=M, axis=1)[:, :n_grains]


def normals_per_bed(field_type: str, grain_size: float, correlation_length: float | None, length: float) -> int:
    """Standard normals behind one untruncated physical bed: K grains (white noise), 2K + 1 (exponential:
    :func:`_exponential_grains`) or the embedding period M (gaussian: :func:`_gaussian_grains`)."""
    _check_lengths(grain_size, length)
    K = grain_count(grain_size, length)
    if field_type == "white_noise":
        return K
    if field_type == "exponential":
        return 2 * K + 1
    if field_type == "gaussian":
        return _gaussian_embedding(K, float(grain_size) / float(correlation_length))[0]
    raise ValueError(f"field_type must be one of {FIELD_TYPES}, got {field_type!r}")


def _check_bed_arguments(mean, sigma, field_type, grain_size, correlation_length, length, bounds):
    """(lo, hi) after the argument checks shared by the physical-bed functions."""
    _check_sigma(sigma)
    _check_lengths(grain_size, length)
    if field_type not in FIELD_TYPES:
        raise ValueError(f"field_type must be one of {FIELD_TYPES}, got {field_type!r}")
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be a pair (lo, hi), got {bounds!r}") from None
    if not (_is_real(lo) and _is_real(hi) and 0.0 <= lo < hi <= 1.0):
        raise ValueError(f"bounds must satisfy 0 <= lo < hi <= 1, got {bounds!r}")
    if not _is_real(mean) or not lo < mean < hi:
        raise ValueError(f"mean must be a finite number strictly inside bounds {bounds!r}, got {mean!r}")
    if field_type != "white_noise":
        if correlation_length is None or not _is_real(correlation_length) or correlation_length <= 0:
            raise ValueError(f"correlation_length must be a positive finite number for field_type "
                             f"{field_type!r}, got {correlation_length!r}")
        if field_type == "gaussian" and correlation_length > GAUSSIAN_MAX_LENGTH_RATIO * grain_size:
            raise ValueError(f"grain_size must be >= correlation_length/{GAUSSIAN_MAX_LENGTH_RATIO:g} for the "
                             f"gaussian field, got {grain_size!r} and {correlation_length!r}")
    return float(lo), float(hi)


def grains_from_normals(z, mean, sigma, field_type, grain_size, correlation_length, length,
                        bounds=(0.55, 0.99)):
    """The grain values (m, K) of physical beds from standard normals z (m, :func:`normals_per_bed`), and a
    flag ``inside`` (m,): the law of :func:`sample_grains` as a function of a standard-normal input.

    White noise: the truncated inverse CDF per grain (i.i.d. truncated normals, every bed inside). Correlated
    types: mean + sigma times the untruncated grain averages, the same map that :func:`sample_grains` applies
    to its normals; the rejection sampler's law is this bed conditioned on ``inside`` (every grain in the
    bounds). ``sigma == 0``: the uniform bed.
    """
    lo, hi = _check_bed_arguments(mean, sigma, field_type, grain_size, correlation_length, length, bounds)
    z = np.atleast_2d(np.asarray(z, dtype=np.float64))
    K = grain_count(grain_size, length)
    n = normals_per_bed(field_type, grain_size, correlation_length, length)
    if z.ndim != 2 or z.shape[1] != n:
        raise ValueError(f"z must have shape (m, {n}) for this bed ({field_type}, {K} grains), got {z.shape}")
    mean, sigma = float(mean), float(sigma)
    if sigma == 0.0:
        return np.full((z.shape[0], K), mean), np.ones(z.shape[0], dtype=bool)
    if field_type == "white_noise":
        return _truncated_normal_from(z, mean, sigma, lo, hi), np.ones(z.shape[0], dtype=bool)
    b = float(grain_size) / float(correlation_length)
    unit = _exponential_grains(z, K, b) if field_type == "exponential" else _gaussian_grains(z, K, b)
    grains = mean + sigma * unit
    return grains, np.all((grains >= lo) & (grains <= hi), axis=1)


def sample_grains(rng, mean, sigma, field_type, grain_size, correlation_length, length, bounds=(0.55, 0.99),
                  *, max_attempts: int = MAX_ATTEMPTS) -> tuple[np.ndarray, int]:
    """One physical bed: the K grain values, truncated to ``bounds`` by rejection, and the rejections.

    White noise: i.i.d. N(mean, sigma^2) per grain, each offending grain redrawn (:func:`sample_porosity`
    on the grains: one rejection per redrawn grain). Correlated types: the whole bed redrawn from fresh
    normals (:func:`grains_from_normals`) while any grain is outside (one rejection per redrawn bed).
    ``sigma == 0`` gives the uniform bed and consumes no random numbers. ValueError on a bad argument or
    when no bed is accepted within ``max_attempts``.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    lo, hi = _check_bed_arguments(mean, sigma, field_type, grain_size, correlation_length, length, bounds)
    if not _is_int(max_attempts) or max_attempts < 1:
        raise ValueError(f"max_attempts must be a positive integer, got {max_attempts!r}")
    K = grain_count(grain_size, length)
    if float(sigma) == 0.0:
        return np.full(K, float(mean)), 0
    if field_type == "white_noise":
        return sample_porosity(rng, K, float(grain_size), mean, sigma, "white_noise", None, (lo, hi),
                               max_attempts=max_attempts)
    n = normals_per_bed(field_type, grain_size, correlation_length, length)
    for rejections in range(max_attempts + 1):
        grains, inside = grains_from_normals(rng.standard_normal((1, n)), mean, sigma, field_type, grain_size,
                                             correlation_length, length, (lo, hi))
        if inside[0]:
            return grains[0], rejections
    raise ValueError(f"no bed inside bounds ({lo:g}, {hi:g}) after {max_attempts} attempts (field_type="
                     f"{field_type!r}, grain_size={grain_size!r}, mean={mean:g}, sigma={sigma:g}, "
                     f"correlation_length={correlation_length!r}); widen the bounds or reduce sigma")


@functools.lru_cache(maxsize=64)
def _averaging_plan(grain_size: float, length: float, cells: int):
    """How :func:`cell_averages` averages K grains over ``cells`` cells (exact integer geometry).

    In units of length/D, D = lcm(q, cells) with grain_size/length = p/q, a grain is G = p D/q units long
    and a cell C = D/cells. Both edges lie on the lattice of h = gcd(G, C) units, c = C/h lattice cells per
    solver cell, each lattice cell inside one grain. If c is a power of two: ("dyadic", G/h, log2 c), the
    lattice of the grains' values halved log2(c) times by pairwise means. Otherwise ("weights", grain
    index, weight, first entry of each cell): the overlap of every (cell, grain) pair over C, rounded once.
    """
    p, q = _grain_ratio(grain_size, length)
    D = math.lcm(q, cells)
    G, C = p * (D // q), D // cells
    h = math.gcd(G, C)
    c = C // h
    if c & (c - 1) == 0 and cells * c <= _MAX_FINE:
        return ("dyadic", G // h, c.bit_length() - 1)
    index, weight, starts = [], [], []
    for i in range(cells):
        start, end = i * C, (i + 1) * C
        starts.append(len(index))
        k = start // G
        while k * G < end:
            index.append(k)
            weight.append(float(Fraction(min(end, (k + 1) * G) - max(start, k * G), C)))
            k += 1
    return ("weights", np.array(index), np.array(weight), np.array(starts))


def cell_averages(grains, grain_size: float, length: float, cells: int) -> np.ndarray:
    """The exact averages over the ``cells`` cells of [0, length] of the bed whose grain values are
    ``grains`` (..., K): a cell inside one grain takes that grain's value (bit for bit); any other cell the
    overlap-weighted mean of its grains (round-off only).

    Nested grids: when a cell holds a power of two of the lattice cells of :func:`_averaging_plan` (for
    example 100 um grains on 200, 400, 800, 1600 cells of a 16 mm bed), the averages are pairwise means of
    that lattice, so a grid's values are bit for bit the pairwise means 0.5 (a + b) of the grid with twice
    the cells; otherwise they agree with them to round-off.
    """
    _check_lengths(grain_size, length)
    if not _is_int(cells) or cells < 1:
        raise ValueError(f"cells must be a positive integer, got {cells!r}")
    grains = np.asarray(grains, dtype=np.float64)
    K = grain_count(grain_size, length)
    if grains.ndim < 1 or grains.shape[-1] != K:
        raise ValueError(f"grains must have {K} values on the last axis (grain_size {grain_size!r} m in "
                         f"length {length!r} m), got shape {grains.shape}")
    cells = int(cells)
    rows = grains.reshape(-1, K)
    plan = _averaging_plan(float(grain_size), float(length), cells)
    if plan[0] == "dyadic":
        _, per_grain, levels = plan
        n_fine = cells << levels
        out = np.empty((rows.shape[0], cells))
        block = max(1, _MAX_FINE // n_fine)
        for b0 in range(0, rows.shape[0], block):
            fine = np.repeat(rows[b0:b0 + block], per_grain, axis=1)[:, :n_fine]
            for _ in range(levels):
                fine = 0.5 * (fine[:, 0::2] + fine[:, 1::2])
            out[b0:b0 + block] = fine
    else:
        _, index, weight, starts = plan
        out = np.add.reduceat(rows[:, index] * weight, starts, axis=1)
    return out.reshape(grains.shape[:-1] + (cells,))


@dataclass(frozen=True)
class Bed:
    """One physical bed: the ``grains`` (K,) values, the ``grain_size`` and the bed ``length`` (m), and
    the ``rejections`` of its sampling."""

    grains: np.ndarray
    grain_size: float
    length: float
    rejections: int

    def cell_averages(self, cells: int) -> np.ndarray:
        """alpha_s (cells,) on the grid of ``cells`` uniform cells of [0, length] (:func:`cell_averages`)."""
        return cell_averages(self.grains, self.grain_size, self.length, cells)


def _physical_field(porosity):
    field = porosity.field
    if getattr(field, "grain_size", None) is None:
        raise ValueError("porosity.field.grain_size is null: a per-cell field has no bed independent of the "
                         "grid (sample it per cell with sample_porosity)")
    return field


def sample_bed(porosity, seed: int, sigma: float, realization: int, length: float, *,
               max_attempts: int = MAX_ATTEMPTS) -> Bed:
    """The physical bed of ``realization`` at standard deviation ``sigma``: :func:`sample_grains` with
    ``bed_rng(seed, sigma, realization)``.

    ``porosity`` is a :class:`pipeline.config.Porosity` (its ``mean``, ``bounds`` and ``field``: ``type``,
    ``correlation_length``, ``grain_size``, which must not be null); ``sigma`` need not be in its list.
    """
    field = _physical_field(porosity)
    rng = bed_rng(seed, sigma, realization)
    grains, rejections = sample_grains(rng, porosity.mean, sigma, field.type, field.grain_size,
                                       field.correlation_length, length, tuple(porosity.bounds),
                                       max_attempts=max_attempts)
    grains.setflags(write=False)
    return Bed(grains, float(field.grain_size), float(length), int(rejections))


def sample_field(porosity, seed: int, sigma: float, realization: int, cells, length: float, *,
                 max_attempts: int = MAX_ATTEMPTS):
    """alpha_s on one grid, or on several grids from the same bed: the cell averages of
    ``sample_bed(porosity, seed, sigma, realization, length)``.

    ``cells`` an integer: an array (cells,). ``cells`` a sequence of integers (e.g. (N, 2N) for a
    multilevel estimator): a tuple of arrays, one per grid, all averages of the one bed (one draw).
    The result depends on (porosity, seed, sigma, realization, length, cells) only.
    """
    bed = sample_bed(porosity, seed, sigma, realization, length, max_attempts=max_attempts)
    if _is_int(cells):
        return bed.cell_averages(cells)
    return tuple(bed.cell_averages(n) for n in cells)


def field_normals(porosity, cells: int, length: float) -> int:
    """The length of the standard-normal input of one field for :func:`porosity_from_normals`: ``cells``
    for a per-cell field, :func:`normals_per_bed` for a physical one."""
    field = porosity.field
    if getattr(field, "grain_size", None) is None:
        return int(cells)
    return normals_per_bed(field.type, field.grain_size, field.correlation_length, length)


def describe_bed(porosity, cells: int, length: float) -> dict:
    """Global attributes naming the bed of a study: ``porosity_field``, ``grain_size`` and
    ``correlation_length`` (m, or a text saying why there is none), ``bed_depends_on_grid`` (1 for a
    per-cell field, whose bed changes with grid.cells) and the sentence ``porosity_bed``."""
    if porosity is None:
        return {"porosity_field": "none", "grain_size": "none (uniform bed, porosity: null)",
                "correlation_length": "none (uniform bed, porosity: null)", "bed_depends_on_grid": 0,
                "porosity_bed": "uniform bed alpha_s = initial.alpha_s (porosity: null)"}
    field = porosity.field
    corr = (float(field.correlation_length) if field.type != "white_noise"
            else "none (white noise: independent values)")
    if field.grain_size is None:
        what = {"white_noise": "white noise drawn per cell",
                "exponential": "exponential covariance sampled at the cell centres",
                "gaussian": "Gaussian covariance sampled at the cell centres"}[field.type]
        return {"porosity_field": field.type, "grain_size": "none (per-cell field)", "correlation_length": corr,
                "bed_depends_on_grid": 1,
                "porosity_bed": f"per-cell field: {what} of the {cells}-cell grid (dx = {length / cells:g} m), so "
                                f"the bed depends on grid.cells"}
    what = {"white_noise": "independent truncated normals per grain",
            "exponential": "grain averages of a field with exponential covariance",
            "gaussian": "grain averages of a field with Gaussian covariance"}[field.type]
    return {"porosity_field": field.type, "grain_size": float(field.grain_size), "correlation_length": corr,
            "bed_depends_on_grid": 0,
            "porosity_bed": f"physical bed: grains of {float(field.grain_size):g} m ({what}), each solver cell "
                            f"the exact average of the bed over the cell: the same bed on every grid"}
