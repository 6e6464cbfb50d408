"""Mesoscale pore-surface temperature model and Arrhenius rate (physics.md 5, 6.1).

Closed spherical pores, one per solid shell: alpha_g = (4/3) pi R^3 N_g, shell radius
R_e = (3/(4 pi N_g))^(1/3).  Inside the shell the temperature profile is
T(r) = T_c + (T_ps - T_c) ((delta - r)/L)^n for R <= r <= delta = R + L and T_c beyond (5.4).
"""
import math

from numba import njit

from .flags import FASTMATH

FOUR_PI = 4.0 * math.pi
THIRD = 1.0 / 3.0


@njit(cache=True, fastmath=FASTMATH)
def pore_radius(alpha_g, n_pores):
    """R_g = (3 alpha_g/(4 pi N_g))^(1/3) (physics.md 5.1)."""
    return math.pow(3.0 * alpha_g / (FOUR_PI * n_pores), THIRD)


@njit(cache=True, fastmath=FASTMATH)
def shell_radius(n_pores):
    """R_e = (3/(4 pi N_g))^(1/3) (physics.md 5.1)."""
    return math.pow(3.0 / (FOUR_PI * n_pores), THIRD)


@njit(cache=True, fastmath=FASTMATH)
def compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2):
    """K of the Kapila compaction law D alpha_s/Dt = K d_x u (physics.md eq. 1e)."""
    zs = g1 * (p + pi1)  # rho_s c_s^2
    zg = g2 * (p + pi2)  # rho_g c_g^2
    return (zg - zs) / (zs / a + zg / (1.0 - a))


@njit(cache=True, fastmath=FASTMATH)
def compaction_speed(R, div_u, K, alpha_g):
    """Rdot = max(0, -D R_g/Dt), D ln R_g/Dt = (d_x u/3)(1 - K/alpha_g) (physics.md 5.2).

    Heating only under compaction: re-expansion gives Rdot = 0 (physics.md 5.4, code defect 4).
    """
    # D ln alpha_g/Dt = -K d_x u/alpha_g (alpha_g = 1 - alpha_s) and D ln N_g/Dt = -d_x u
    dlnR = div_u * THIRD * (1.0 - K / alpha_g)
    return max(0.0, -R * dlnR)


@njit(cache=True, fastmath=FASTMATH)
def hotspot_heating(beta_s, Rdot, R, n_pores):
    """Heat conducted through the pore walls per unit mixture volume and time: beta_s Rdot 4 pi R^2 N_g (5.5)."""
    return beta_s * Rdot * FOUR_PI * R * R * n_pores


@njit(cache=True, fastmath=FASTMATH)
def shell_phi(L, R, n):
    """Phi(L) = R^2/(n+1) + 2RL/((n+1)(n+2)) + 2L^2/((n+1)(n+2)(n+3)) (physics.md 5.5).

    The shell integral int_R^{R+L} ((R+L-r)/L)^n r^2 dr equals L Phi(L).
    """
    n1 = n + 1.0
    n2 = n1 * (n + 2.0)
    return R * R / n1 + 2.0 * R * L / n2 + 2.0 * L * L / (n2 * (n + 3.0))


@njit(cache=True, fastmath=FASTMATH)
def _shell_phi_slope(L, R, n):
    n1 = n + 1.0
    n2 = n1 * (n + 2.0)
    return 2.0 * R / n2 + 4.0 * L / (n2 * (n + 3.0))


@njit(cache=True, fastmath=FASTMATH)
def pore_surface_temperature(T_c, dT, A_h, R, R_e, n):
    """Pore-surface temperature from the flux balance and the shell-average constraint (physics.md 5.6).

    Parameters
    ----------
    T_c : core temperature (K), dT = E_hs/cv_s : mean excess temperature of the shell (K),
    A_h = beta_s Rdot/(lambda_s n) : surface gradient coefficient (K/m), R, R_e : pore and shell radii (m),
    n : profile exponent.

    Returns
    -------
    (T_ps, L) : the surface temperature (K) and the thermal layer thickness L* (m), L* <= L_max = R_e - R.

    Notes
    -----
    F(L) = 3 A_h L^2 Phi(L)/V3 - dT is increasing and convex on (0, L_max) with F(0) = -dT < 0, so
    Newton started at L_max decreases monotonically onto the root; no bracket can be lost.
    T_ps >= T_c always.
    """
    if dT <= 0.0:
        return T_c, 0.0
    L_max = R_e - R
    V3 = R_e * R_e * R_e - R * R * R
    c = 3.0 * A_h / V3
    L = L_max
    if A_h > 0.0 and c * L * L * shell_phi(L, R, n) - dT > 0.0:
        tol = 1e-10 * R
        for _ in range(100):
            phi = shell_phi(L, R, n)
            F = c * L * L * phi - dT
            dF = c * (2.0 * L * phi + L * L * _shell_phi_slope(L, R, n))
            step = F / dF
            L -= step
            if step < tol:
                break
        return T_c + A_h * L, L
    # filled shell: the layer spans the whole shell and the profile amplitude follows from the average
    return T_c + dT * V3 / (3.0 * L * shell_phi(L, R, n)), L


@njit(cache=True, fastmath=FASTMATH)
def arrhenius_rate(T_ps, prefactor, Z, T_activation):
    """Rdot = prefactor Z exp(-T*/T_ps) (physics.md eq. 4, 6.1); prefactor = Y_g (paper) or Y_s."""
    return prefactor * Z * math.exp(-T_activation / T_ps)
