"""Stiffened-gas equations of state with the Le Metayer-Massoni-Saurel thermal closure (physics.md 2).

All functions are scalar Numba kernels of one phase (gamma, p_inf, cv); q = 0.  They are inlined into
the lane loops of scheme.py and integrate.py, so they are branch-free (selects) and call-free.
"""
from numba import njit

from .flags import INLINE
from .vmath import exp


@njit(**INLINE)
def pressure(rho, e, gamma, p_inf):
    """p(rho, e) = (gamma - 1) rho e - gamma p_inf (physics.md 2)."""
    return (gamma - 1.0) * rho * e - gamma * p_inf


@njit(**INLINE)
def volumetric_energy(p, gamma, p_inf):
    """rho e(p) = (p + gamma p_inf)/(gamma - 1), internal energy per unit phase volume."""
    return (p + gamma * p_inf) / (gamma - 1.0)


@njit(**INLINE)
def temperature(rho, p, gamma, p_inf, cv):
    """T(rho, p) = (p + p_inf)/((gamma - 1) rho cv) (Le Metayer closure; NOT e/cv, physics.md 2)."""
    return (p + p_inf) / ((gamma - 1.0) * rho * cv)


@njit(**INLINE)
def hugoniot_volume_ratio(p, p0, gamma, p_inf):
    """v_H(p)/v_0 on the stiffened-gas Hugoniot from (p0, v0), closed form (physics.md 2).

    v_H/v0 = [(g+1)(p0+pi) + (g-1)(p+pi)] / [(g+1)(p+pi) + (g-1)(p0+pi)].
    """
    a = p + p_inf
    b = p0 + p_inf
    return ((gamma + 1.0) * b + (gamma - 1.0) * a) / ((gamma + 1.0) * a + (gamma - 1.0) * b)


@njit(**INLINE)
def hugoniot_temperature(p, p0, rho0, gamma, p_inf, cv):
    """Temperature on the phase Hugoniot from (p0, rho0) to p: T = (p + pi) v_H(p)/((g - 1) cv)
    (physics.md 5.3)."""
    v = hugoniot_volume_ratio(p, p0, gamma, p_inf) * (1.0 / rho0)  # invariant reciprocals: hoisted
    return (p + p_inf) * v * (1.0 / ((gamma - 1.0) * cv))


@njit(**INLINE)
def isentrope_pressure_log(p, log_ratio, gamma, p_inf):
    """Phase pressure after a density change rho*/rho along the isentrope, (p + pi)(rho*/rho)^g - pi, from
    ln(rho*/rho): both phases of an HLLC star state share one logarithm (physics.md 4.2).

    The power is exp(g ln ratio) by the vectorisable vmath kernels (within ~1 ulp here, where the ratio is
    close to 1), not the C library's pow.
    """
    return (p + p_inf) * exp(gamma * log_ratio) - p_inf


@njit(**INLINE)
def hugoniot_pressure_log(p, ratio, log_ratio, gamma, p_inf):
    """Phase pressure after rho*/rho = ratio along the phase Hugoniot (physics.md 4.2 option); ln(ratio) is
    given for the isentrope fallback.

    p* = (p + pi) [(g+1) ratio - (g-1)] / [(g+1) - (g-1) ratio] - pi is rational, with a pole at
    ratio = (g+1)/(g-1).  Where the denominator is at most 5 % of g + 1 the isentrope is used instead.  Both
    branches are evaluated and one is selected, which keeps the lane loops branch-free.
    """
    den = (gamma + 1.0) - (gamma - 1.0) * ratio
    hug = (p + p_inf) * ((gamma + 1.0) * ratio - (gamma - 1.0)) / den - p_inf
    return isentrope_pressure_log(p, log_ratio, gamma, p_inf) if den <= 0.05 * (gamma + 1.0) else hug
