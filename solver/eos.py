"""Stiffened-gas equations of state with the Le Metayer-Massoni-Saurel thermal closure (physics.md 2).

All functions are scalar Numba kernels of one phase (gamma, p_inf, cv); q = 0.
"""
import math

from numba import njit

from .flags import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def pressure(rho, e, gamma, p_inf):
    """p(rho, e) = (gamma - 1) rho e - gamma p_inf (physics.md 2)."""
    return (gamma - 1.0) * rho * e - gamma * p_inf


@njit(cache=True, fastmath=FASTMATH)
def volumetric_energy(p, gamma, p_inf):
    """rho e(p) = (p + gamma p_inf)/(gamma - 1), internal energy per unit phase volume."""
    return (p + gamma * p_inf) / (gamma - 1.0)


@njit(cache=True, fastmath=FASTMATH)
def temperature(rho, p, gamma, p_inf, cv):
    """T(rho, p) = (p + p_inf)/((gamma - 1) rho cv) (Le Metayer closure; NOT e/cv, physics.md 2)."""
    return (p + p_inf) / ((gamma - 1.0) * rho * cv)


@njit(cache=True, fastmath=FASTMATH)
def sound_speed_sq(rho, p, gamma, p_inf):
    """c^2 = gamma (p + p_inf)/rho."""
    return gamma * (p + p_inf) / rho


@njit(cache=True, fastmath=FASTMATH)
def hugoniot_volume_ratio(p, p0, gamma, p_inf):
    """v_H(p)/v_0 on the stiffened-gas Hugoniot from (p0, v0), closed form (physics.md 2).

    v_H/v0 = [(g+1)(p0+pi) + (g-1)(p+pi)] / [(g+1)(p+pi) + (g-1)(p0+pi)].
    """
    a = p + p_inf
    b = p0 + p_inf
    return ((gamma + 1.0) * b + (gamma - 1.0) * a) / ((gamma + 1.0) * a + (gamma - 1.0) * b)


@njit(cache=True, fastmath=FASTMATH)
def hugoniot_temperature(p, p0, rho0, gamma, p_inf, cv):
    """Temperature on the phase Hugoniot from (p0, rho0) to p: T = (p + pi) v_H(p)/((g - 1) cv) (physics.md 5.3)."""
    v = hugoniot_volume_ratio(p, p0, gamma, p_inf) / rho0
    return (p + p_inf) * v / ((gamma - 1.0) * cv)


@njit(cache=True, fastmath=FASTMATH)
def isentrope_pressure(p, ratio, gamma, p_inf):
    """Phase pressure after a density change rho*/rho = ratio along the isentrope: (p+pi) ratio^g - pi."""
    return (p + p_inf) * math.pow(ratio, gamma) - p_inf


@njit(cache=True, fastmath=FASTMATH)
def hugoniot_pressure(p, ratio, gamma, p_inf):
    """Phase pressure after rho*/rho = ratio along the Hugoniot (rational; valid for ratio < (g+1)/(g-1)).

    p* = (p+pi) [(g+1) ratio - (g-1)] / [(g+1) - (g-1) ratio] - pi.  Falls back to the isentrope where the
    Hugoniot is undefined (physics.md 4.2).
    """
    den = (gamma + 1.0) - (gamma - 1.0) * ratio
    if den <= 0.05 * (gamma + 1.0):
        return isentrope_pressure(p, ratio, gamma, p_inf)
    return (p + p_inf) * ((gamma + 1.0) * ratio - (gamma - 1.0)) / den - p_inf
