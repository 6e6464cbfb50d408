"""Configuration energy B_s(alpha_s) and configuration pressure beta_s (physics.md 3).

g(a) = (1-a)^m ln(1-a),  G(a) = g(a) - g(a0) - g'(a0)(a - a0) for a > a0 (else 0),
B(a) = (A/n) G^n,  B'(a) = A G^(n-1) [g'(a) - g'(a0)],  beta_s = a rho_s B'(a).

g(a0) and g'(a0) depend only on the parameters: the lane kernels take them precomputed
(``configuration_constants``, once per kernel call).  With s = 1 - a and l = ln s, one logarithm and one
exponential give both g = s s^(m-1) l and g' = -s^(m-1) (m l + 1); the powers use the vectorisable
kernels of vmath.py.
"""
from numba import njit

from .flags import INLINE
from .vmath import exp, log

# 1 - a is clipped here before the logarithm (physics.md 3); B stays bounded as a -> 1
ONE_MINUS_A_MIN = 1e-12


@njit(**INLINE)
def _g_dg(a, m):
    """(g(a), g'(a)) with g = (1-a)^m ln(1-a)."""
    s = max(1.0 - a, ONE_MINUS_A_MIN)
    return _g_dg_log(s, log(s), m)


@njit(**INLINE)
def _g_dg_log(s, ls, m):
    """(g, g') from s = max(1 - a, ONE_MINUS_A_MIN) and ls = ln s."""
    sm1 = exp((m - 1.0) * ls)  # s^(m-1)
    return s * sm1 * ls, -sm1 * (m * ls + 1.0)


@njit(**INLINE)
def clipped_log_one_minus(a, log_alpha_g):
    """(s, ln s) with s = max(1 - a, ONE_MINUS_A_MIN), from ln(1 - a) already computed for another term
    (the pore radius): the same bits as ln(s) computed afresh, without a second logarithm."""
    s = 1.0 - a
    clip = not (s >= ONE_MINUS_A_MIN)
    return (ONE_MINUS_A_MIN if clip else s), (log(ONE_MINUS_A_MIN) if clip else log_alpha_g)


@njit(**INLINE)
def configuration_constants(m, a0):
    """(g(a0), g'(a0)), the constant terms of G (physics.md 3)."""
    return _g_dg(a0, m)


@njit(**INLINE)
def _G_of(a, g, A, a0, g0, dg0):
    """G(a) = g(a) - g(a0) - g'(a0)(a - a0) for a > a0, else 0, from g = g(a)."""
    G = g - g0 - dg0 * (a - a0)
    G = max(G, 0.0)  # G >= 0 by convexity of g; max() only absorbs round-off at a ~ a0
    return G if (a > a0 and A != 0.0) else 0.0


@njit(**INLINE)
def _G_dg(a, A, m, a0, g0, dg0):
    g, dg = _g_dg(a, m)
    return _G_of(a, g, A, a0, g0, dg0), dg


@njit(**INLINE)
def _slope_of(G, dg, A, n, dg0):
    """dB_s/dalpha_s = A G^(n-1) [g'(a) - g'(a0)], 0 where G = 0."""
    Bp = A * exp((n - 1.0) * log(G)) * (dg - dg0)
    return Bp if G > 0.0 else 0.0


@njit(**INLINE)
def configuration_energy(a, A, m, n, a0):
    """B_s(alpha_s) in J/kg (physics.md 3)."""
    g0, dg0 = configuration_constants(m, a0)
    G, _ = _G_dg(a, A, m, a0, g0, dg0)
    B = (A / n) * exp(n * log(G))
    return B if G > 0.0 else 0.0


@njit(**INLINE)
def configuration_slope_c(a, A, m, n, a0, g0, dg0):
    """dB_s/dalpha_s in J/kg with precomputed (g(a0), g'(a0)); branch-free (physics.md 3)."""
    G, dg = _G_dg(a, A, m, a0, g0, dg0)
    return _slope_of(G, dg, A, n, dg0)


@njit(**INLINE)
def configuration_pressure_c(a, rho_s, A, m, n, a0, g0, dg0):
    """beta_s = alpha_s rho_s dB_s/dalpha_s in Pa with precomputed (g(a0), g'(a0)) (physics.md 1.2, 3)."""
    return a * rho_s * configuration_slope_c(a, A, m, n, a0, g0, dg0)


@njit(**INLINE)
def configuration_pressure_log(a, rho_s, s, ls, A, m, n, a0, g0, dg0):
    """``configuration_pressure_c`` from (s, ln s) of ``clipped_log_one_minus``: the same bits."""
    g, dg = _g_dg_log(s, ls, m)
    return a * rho_s * _slope_of(_G_of(a, g, A, a0, g0, dg0), dg, A, n, dg0)


@njit(**INLINE)
def configuration_pressure(a, rho_s, A, m, n, a0):
    """beta_s = alpha_s rho_s dB_s/dalpha_s in Pa (physics.md 1.2, 3)."""
    g0, dg0 = configuration_constants(m, a0)
    return configuration_pressure_c(a, rho_s, A, m, n, a0, g0, dg0)
