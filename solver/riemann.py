"""HLLC approximate Riemann solver for the six-equation relaxation system (physics.md 4.2).

Left and right states are relaxed primitive states (alpha_s, rho_s, rho_g, u, p, n_g, E_hs) in pressure
equilibrium.  Wave speeds use the EOS frozen sound speed c_f^2 = Y_s c_s^2 + Y_g c_g^2 (Davis estimates).
Phase energies in the star regions follow each phase's isentrope (default) or Hugoniot.
"""
import math

from numba import njit

from .eos import hugoniot_pressure, isentrope_pressure
from .flags import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def frozen_sound_speed(a, rs, rg, p, g1, pi1, g2, pi2):
    """c_f = sqrt(Y_s c_s^2 + Y_g c_g^2) (physics.md 1.1), the speed of the relaxation system."""
    rho = a * rs + (1.0 - a) * rg
    # Y_k c_k^2 = (a_k r_k / rho) g_k (p + pi_k)/r_k = a_k g_k (p + pi_k)/rho
    return math.sqrt((a * g1 * (p + pi1) + (1.0 - a) * g2 * (p + pi2)) / rho)


@njit(cache=True, fastmath=FASTMATH)
def _star_phase_energy(a, r, p, ratio, g, pi, star_code):
    """alpha_k rho_k* e_k* of one phase in a star region, rho_k*/rho_k = ratio (physics.md 4.2)."""
    if star_code == 1:
        ps = hugoniot_pressure(p, ratio, g, pi)
    else:
        ps = isentrope_pressure(p, ratio, g, pi)
    # rho* e* = (p* + g pi)/(g-1) per unit phase volume, times the (unchanged) volume fraction
    return a * (ps + g * pi) / (g - 1.0)


@njit(cache=True, fastmath=FASTMATH)
def hllc_flux(aL, rsL, rgL, uL, pL, ngL, ehL, aR, rsR, rgR, uR, pR, ngR, ehR, g1, pi1, g2, pi2, star_code,
              s_fixed):
    """HLLC flux through one face (physics.md 4.2).

    Returns
    -------
    tuple
        (F_au, F_ars, F_arg, F_mom, F_ene, F_ares, F_areg, F_ng, F_ehs, u_face): the fluxes of the
        conserved and non-conservative variables of ``state.py`` (F_au = u* alpha_upwind is the flux used by
        the alpha_s update) and the face velocity u* used by the non-conservative terms.

    Notes
    -----
    ``s_fixed`` (NaN for interior faces) is the exact contact speed of a wall or piston face.  The mirror
    ghost state gives S_M = v there in exact arithmetic; imposing it makes the wall mass and energy fluxes
    exactly zero instead of round-off.  The star fluxes of mass, momentum, energy and scalars use the
    equivalent forms U*_K S_M + (0, P*, P* S_M) for the same reason; the phase energies, which are not
    conserved, use F_K + S_K (U*_K - U_K) (physics.md 4.2).
    """
    # left state
    ars_L = aL * rsL
    arg_L = (1.0 - aL) * rgL
    rho_L = ars_L + arg_L
    ares_L = aL * (pL + g1 * pi1) / (g1 - 1.0)
    areg_L = (1.0 - aL) * (pL + g2 * pi2) / (g2 - 1.0)
    rE_L = ares_L + areg_L + 0.5 * rho_L * uL * uL
    cL = frozen_sound_speed(aL, rsL, rgL, pL, g1, pi1, g2, pi2)
    # right state
    ars_R = aR * rsR
    arg_R = (1.0 - aR) * rgR
    rho_R = ars_R + arg_R
    ares_R = aR * (pR + g1 * pi1) / (g1 - 1.0)
    areg_R = (1.0 - aR) * (pR + g2 * pi2) / (g2 - 1.0)
    rE_R = ares_R + areg_R + 0.5 * rho_R * uR * uR
    cR = frozen_sound_speed(aR, rsR, rgR, pR, g1, pi1, g2, pi2)

    sL = min(uL - cL, uR - cR)
    sR = max(uL + cL, uR + cR)
    if s_fixed == s_fixed:
        sM = s_fixed
    else:
        sM = (pR - pL + rho_L * uL * (sL - uL) - rho_R * uR * (sR - uR)) / (rho_L * (sL - uL) - rho_R * (sR - uR))

    if sM >= 0.0:
        a, ars, arg, rho, u, p, rE, ares, areg, rs, rg, S = aL, ars_L, arg_L, rho_L, uL, pL, rE_L, ares_L, areg_L, rsL, rgL, sL
        ng, eh = ngL, ehL
    else:
        a, ars, arg, rho, u, p, rE, ares, areg, rs, rg, S = aR, ars_R, arg_R, rho_R, uR, pR, rE_R, ares_R, areg_R, rsR, rgR, sR
        ng, eh = ngR, ehR

    # physical flux of the upwind side
    f_ars = ars * u
    f_arg = arg * u
    f_mom = rho * u * u + p
    f_ene = (rE + p) * u
    f_ares = ares * u
    f_areg = areg * u
    u_face = u
    if (sM >= 0.0 and sL < 0.0) or (sM < 0.0 and sR > 0.0):
        # star region on the upwind side of the contact: F* = F + S (U* - U)
        ratio = (S - u) / (S - sM)
        p_star = p + rho * (u - S) * (u - sM)
        rE_star = ((S - u) * rE - p * u + p_star * sM) / (S - sM)
        f_ars = ars * ratio * sM
        f_arg = arg * ratio * sM
        f_mom = rho * ratio * sM * sM + p_star
        f_ene = (rE_star + p_star) * sM
        f_ares += S * (_star_phase_energy(a, rs, p, ratio, g1, pi1, star_code) - ares)
        f_areg += S * (_star_phase_energy(1.0 - a, rg, p, ratio, g2, pi2, star_code) - areg)
        u_face = sM
    f_rho = f_ars + f_arg
    # passive scalars ride on the mass fluxes of the upwind side: N_g = rho n_g, (a rho)_s E_hs
    return a * u_face, f_ars, f_arg, f_mom, f_ene, f_ares, f_areg, f_rho * ng, f_ars * eh, u_face
