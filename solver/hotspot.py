"""Mesoscale pore-surface temperature model and Arrhenius rate (physics.md 5, 6.1).

Closed spherical pores, one per solid shell: alpha_g = (4/3) pi R^3 N_g, shell radius
R_e = (3/(4 pi N_g))^(1/3).  Inside the shell the temperature profile is
T(r) = T_c + (T_ps - T_c) ((delta - r)/L)^n for R <= r <= delta = R + L and T_c beyond (5.4).

The pieces are branch-free scalar kernels, inlined into the lane loops of scheme.py and integrate.py;
``pore_surface_temperature`` composes them for one cell (the lane loop of ``hotspot_pass.hotspot_step``
runs the same Newton iteration lane by lane, with the same arithmetic).
"""
import math

from numba import njit

from .flags import INLINE
from .vmath import exp, log

FOUR_PI = 4.0 * math.pi
THIRD = 1.0 / 3.0
NEWTON_MAX_ITER = 100
# Face-velocity jumps below ROUNDOFF_COMPRESSION * max(|u| + c_f) (about 1000 ulps of the fastest signal
# speed, ~7e-10 m/s in the HMX bed) are round-off, not compaction: a bed at rest at uniform pressure has
# face velocities of ~1e-13 m/s from the last-bit differences that the relaxation leaves in p (p_inf/p ~
# 3e4).  They deposit no pore-wall heat, so E_hs stays exactly 0 ahead of the wave instead of collecting
# ~1e-12 J/kg of noise (and the hot-spot passes are skipped there).  A real compaction wave has jumps of
# ~1e-2 to 1e2 m/s.  0.0 restores heating for every negative jump.
ROUNDOFF_COMPRESSION = 1000.0 * 2.220446049250313e-16
NEWTON_RTOL = 1e-10  # Newton stops when its step is below NEWTON_RTOL * R


@njit(**INLINE)
def pore_geometry(alpha_g, n_pores):
    """(R_g, R_e, V3) of physics.md 5.1 from one logarithm of the shell volume.

    R_e^3 = 3/(4 pi N_g) = q, R_g^3 = alpha_g q, so R_e = exp(ln q/3), R_g = exp((ln q + ln alpha_g)/3) and
    the shell volume factor V3 = R_e^3 - R_g^3 = (1 - alpha_g) q exactly (no cancellation).  The radii are
    within ~10 ulp (|ln q|/3 ~ 12 amplifies the rounding of ln q), far below any physical tolerance.
    """
    return pore_geometry_log(alpha_g, log(alpha_g), n_pores)


@njit(**INLINE)
def pore_geometry_log(alpha_g, log_alpha_g, n_pores):
    """``pore_geometry`` with ln(alpha_g) given (shared with the configuration pressure)."""
    q = 3.0 / (FOUR_PI * n_pores)
    lq = log(q)
    return exp((lq + log_alpha_g) * THIRD), exp(lq * THIRD), (1.0 - alpha_g) * q


@njit(**INLINE)
def compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2):
    """K of the Kapila compaction law D alpha_s/Dt = K d_x u (physics.md eq. 1e)."""
    zs = g1 * (p + pi1)  # rho_s c_s^2
    zg = g2 * (p + pi2)  # rho_g c_g^2
    return (zg - zs) / (zs / a + zg / (1.0 - a))


@njit(**INLINE)
def radius_rate_factor(a, p, g1, pi1, g2, pi2):
    """1 - K/alpha_g = rho_s c_s^2 / (alpha_g rho_s c_s^2 + alpha_s rho_g c_g^2), in closed form.

    With K = a alpha_g (z_g - z_s)/(alpha_g z_s + a z_g) (eq. 1e, z_k = rho_k c_k^2):
    alpha_g - K = alpha_g z_s/(alpha_g z_s + a z_g).  It is positive in every admissible state, so the
    pore radius shrinks exactly where the flow compresses (d_x u < 0).
    """
    zs = g1 * (p + pi1)
    zg = g2 * (p + pi2)
    return zs / ((1.0 - a) * zs + a * zg)


@njit(**INLINE)
def compaction_heating(beta_s, div_u, a, p, g1, pi1, g2, pi2):
    """beta_s Rdot 4 pi R^2 N_g (physics.md 5.5) without the pore radius.

    Rdot = -R (d_x u/3)(1 - K/alpha_g) and (4/3) pi R^3 N_g = alpha_g give
    beta_s Rdot 4 pi R^2 N_g = -beta_s d_x u alpha_g (1 - K/alpha_g); zero unless d_x u < 0 (compaction).
    """
    h = -beta_s * div_u * (1.0 - a) * radius_rate_factor(a, p, g1, pi1, g2, pi2)
    return h if div_u < 0.0 else 0.0


@njit(**INLINE)
def shell_phi(L, R, n):
    """Phi(L) = R^2/(n+1) + 2RL/((n+1)(n+2)) + 2L^2/((n+1)(n+2)(n+3)) (physics.md 5.5).

    The shell integral int_R^{R+L} ((R+L-r)/L)^n r^2 dr equals L Phi(L).
    """
    n1 = n + 1.0
    n2 = n1 * (n + 2.0)
    # reciprocals of the (loop-invariant) constants: hoisted out of the lane and Newton loops
    return R * R * (1.0 / n1) + 2.0 * R * L * (1.0 / n2) + 2.0 * L * L * (1.0 / (n2 * (n + 3.0)))


@njit(**INLINE)
def _shell_phi_slope(L, R, n):
    n1 = n + 1.0
    n2 = n1 * (n + 2.0)
    return 2.0 * R * (1.0 / n2) + 4.0 * L * (1.0 / (n2 * (n + 3.0)))


@njit(**INLINE)
def surface_setup(dT, A_h, R, R_e, V3, n):
    """Start of the T_ps solve of physics.md 5.6 for one cell.

    Returns (L0, c, newton, dT_filled): the Newton start L0, c = 3 A_h/V3 of F(L) = c L^2 Phi(L) - dT,
    whether the flux-balance root lies inside the shell (F(L_max) > 0, L_max = R_e - R: Newton), and
    otherwise the filled-shell excess T_ps - T_c = dT V3/(3 L_max Phi(L_max)).

    F is a polynomial c (R^2 L^2/n1 + 2 R L^3/n2 + 2 L^4/n3) - dT with positive coefficients
    (n1 = n+1, n2 = n1 (n+2), n3 = n2 (n+3)), so the first and the last term alone bound the root from
    above: L* <= (dT n1/(c R^2))^(1/2) and L* <= (dT n3/(2 c))^(1/4).  Newton started at the smallest of
    these and L_max still decreases monotonically onto the root (F convex, increasing, F(L0) >= 0) but needs
    a handful of steps instead of the ~30 it takes from L_max when the layer is thin.
    """
    L_max = R_e - R
    c = 3.0 * A_h / V3
    phi = shell_phi(L_max, R, n)
    newton = A_h > 0.0 and c * L_max * L_max * phi - dT > 0.0
    n1 = n + 1.0
    n3 = n1 * (n + 2.0) * (n + 3.0)
    x = dT / c
    L2 = math.sqrt(x * n1) / R
    L4 = math.sqrt(math.sqrt(0.5 * x * n3))
    L0 = min(L_max, min(L2, L4))
    L0 = L0 if L0 > 0.0 else L_max  # c = 0 or dT = 0: no Newton anyway
    return L0, c, newton, dT * V3 / (3.0 * L_max * phi)


@njit(**INLINE)
def newton_step(L, c, dT, R, n):
    """One Newton step on F(L) = c L^2 Phi(L) - dT; returns (L - step, step)."""
    phi = shell_phi(L, R, n)
    F = c * L * L * phi - dT
    dF = c * (2.0 * L * phi + L * L * _shell_phi_slope(L, R, n))
    step = F / dF
    return L - step, step


@njit(**INLINE)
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
    Newton started above the root (``surface_setup``) decreases monotonically onto it; no bracket can be
    lost.  T_ps >= T_c always.
    """
    if dT <= 0.0:
        return T_c, 0.0
    V3 = R_e * R_e * R_e - R * R * R
    L, c, newton, dT_filled = surface_setup(dT, A_h, R, R_e, V3, n)
    if newton:
        tol = NEWTON_RTOL * R
        for _ in range(NEWTON_MAX_ITER):
            L, step = newton_step(L, c, dT, R, n)
            if step < tol:
                break
        return T_c + A_h * L, L
    # filled shell: the layer spans the whole shell and the profile amplitude follows from the average
    return T_c + dT_filled, R_e - R


@njit(**INLINE)
def arrhenius_rate(T_ps, prefactor, Z, T_activation):
    """Rdot = prefactor Z exp(-T*/T_ps) (physics.md eq. 4, 6.1); prefactor = Y_g (paper) or Y_s."""
    return prefactor * Z * exp(-T_activation / T_ps)
