"""Configuration energy B_s(alpha_s) and configuration pressure beta_s (physics.md 3).

g(a) = (1-a)^m ln(1-a),  G(a) = g(a) - g(a0) - g'(a0)(a - a0) for a > a0 (else 0),
B(a) = (A/n) G^n,  B'(a) = A G^(n-1) [g'(a) - g'(a0)],  beta_s = a rho_s B'(a).
"""
import math

from numba import njit

from .flags import FASTMATH

# 1 - a is clipped here before the logarithm (physics.md 3); B stays bounded as a -> 1
ONE_MINUS_A_MIN = 1e-12


@njit(cache=True, fastmath=FASTMATH)
def _g(a, m):
    s = max(1.0 - a, ONE_MINUS_A_MIN)
    return math.pow(s, m) * math.log(s)


@njit(cache=True, fastmath=FASTMATH)
def _dg(a, m):
    s = max(1.0 - a, ONE_MINUS_A_MIN)
    return -math.pow(s, m - 1.0) * (m * math.log(s) + 1.0)


@njit(cache=True, fastmath=FASTMATH)
def _G(a, A, m, a0):
    if a <= a0 or A == 0.0:
        return 0.0
    G = _g(a, m) - _g(a0, m) - _dg(a0, m) * (a - a0)
    return max(G, 0.0)  # G >= 0 by convexity of g; max() only absorbs round-off at a ~ a0


@njit(cache=True, fastmath=FASTMATH)
def configuration_energy(a, A, m, n, a0):
    """B_s(alpha_s) in J/kg (physics.md 3)."""
    G = _G(a, A, m, a0)
    if G <= 0.0:
        return 0.0
    return (A / n) * math.pow(G, n)


@njit(cache=True, fastmath=FASTMATH)
def configuration_energy_slope(a, A, m, n, a0):
    """dB_s/dalpha_s in J/kg (physics.md 3)."""
    G = _G(a, A, m, a0)
    if G <= 0.0:
        return 0.0
    return A * math.pow(G, n - 1.0) * (_dg(a, m) - _dg(a0, m))


@njit(cache=True, fastmath=FASTMATH)
def configuration_pressure(a, rho_s, A, m, n, a0):
    """beta_s = alpha_s rho_s dB_s/dalpha_s in Pa (physics.md 1.2, 3)."""
    return a * rho_s * configuration_energy_slope(a, A, m, n, a0)
