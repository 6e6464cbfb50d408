"""Conserved state from primitive profiles (numpy; used to build initial conditions)."""
import numpy as np

from .state import A_S, AREG, ARES, ARG, ARS, EHS, ENE, MOM, NG, NGP, NVAR


def conserved_state(alpha_s, rho_s, rho_g, u, p, n_pores, prm, E_hs=0.0):
    """U (NVAR, nx + 2 NG, R) in pressure equilibrium from primitive arrays of shape (nx, R).

    ``n_pores`` is N_g (m-3); E_hs (J/kg of solid) defaults to 0.  Ghost cells are left at zero (the
    solver fills ghost primitives itself).
    """
    alpha_s, rho_s, rho_g, u, p, n_pores = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64)
                                                                  for v in (alpha_s, rho_s, rho_g, u, p, n_pores)))
    nx, nr = alpha_s.shape
    U = np.zeros((NVAR, nx + 2 * NG, nr))
    s = slice(NG, NG + nx)
    ag = 1.0 - alpha_s
    ars = alpha_s * rho_s
    arg = ag * rho_g
    rho = ars + arg
    ares = alpha_s * (p + prm.g1 * prm.pi1) / (prm.g1 - 1.0)
    areg = ag * (p + prm.g2 * prm.pi2) / (prm.g2 - 1.0)
    U[A_S, s] = alpha_s
    U[ARS, s] = ars
    U[ARG, s] = arg
    U[MOM, s] = rho * u
    U[ENE, s] = ares + areg + 0.5 * rho * u * u
    U[ARES, s] = ares
    U[AREG, s] = areg
    U[NGP, s] = n_pores
    U[EHS, s] = ars * E_hs
    return U
