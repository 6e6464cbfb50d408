"""Finite-volume kernels over whole arrays: relaxation pass, ghost cells, MUSCL-HLLC right-hand side.

Arrays are ``(variable, x, realization)`` (see ``state.py``); every kernel loops x outside and the
realization inside, and skips realizations whose ``mask`` is False (finished or failed), so a
realization's bits never depend on which other realizations share its batch.
"""
import math

import numpy as np
from numba import njit

from .configuration import configuration_pressure
from .flags import FASTMATH
from .hotspot import compaction_coefficient, compaction_speed, hotspot_heating, pore_radius
from .relaxation import mixture_pressure, relaxed_fraction, relaxed_pressure
from .riemann import frozen_sound_speed, hllc_flux
from .state import (A_S, AREG, ARES, ARG, ARS, BC_PISTON, BC_TRANSMISSIVE, BC_WALL, EHS, ENE, FAIL_ALPHA,
                    FAIL_NAN, FAIL_PRESSURE, MOM, NG, NGP, NPRIM, W_A, W_EHS, W_NG, W_P, W_RG, W_RS, W_U)


@njit(cache=True, fastmath=FASTMATH)
def _fail(status, fail_cell, fail_time, r, code, cell, t):
    if status[r] == 0:
        status[r] = code
        fail_cell[r] = cell
        fail_time[r] = t


@njit(cache=True, fastmath=FASTMATH)
def relax_and_primitives(U, W, smax, mask, status, fail_cell, fail_time, t, skips, prm):
    """Instantaneous pressure relaxation of every interior cell, then primitives and max wave speed.

    physics.md 4.3: closed-form relaxed pressure, volume fractions alpha_k(p), then the mixture pressure
    from the conserved total energy and the phase energies reinitialised from it (energy conserved
    exactly).  Where the reinitialised pressure is inadmissible, the relaxed phase state is kept for
    this cell and stage and counted in ``skips`` (the documented exception of 4.3).  Any other
    inadmissible state fails the realization with a status code, the cell and the time.
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = U.shape[1] - 2 * NG
    nr = U.shape[2]
    for r in range(nr):
        if mask[r]:
            smax[r] = 0.0
    for i in range(NG, NG + nx):
        for r in range(nr):
            if not mask[r]:
                continue
            a1 = U[A_S, i, r]
            ars = U[ARS, i, r]
            arg = U[ARG, i, r]
            ares = U[ARES, i, r]
            areg = U[AREG, i, r]
            mom = U[MOM, i, r]
            ene = U[ENE, i, r]
            if not (math.isfinite(a1) and math.isfinite(ares) and math.isfinite(areg)
                    and math.isfinite(mom) and math.isfinite(ene)):
                _fail(status, fail_cell, fail_time, r, FAIL_NAN, i - NG, t[r])
                mask[r] = False
                continue
            if not (a1 > 0.0 and a1 < 1.0 and ars > 0.0 and arg > 0.0):
                _fail(status, fail_cell, fail_time, r, FAIL_ALPHA, i - NG, t[r])
                mask[r] = False
                continue
            a2 = 1.0 - a1
            p1 = (g1 - 1.0) * ares / a1 - g1 * pi1
            p2 = (g2 - 1.0) * areg / a2 - g2 * pi2
            pr = relaxed_pressure(a1, p1, a2, p2, g1, pi1, g2, pi2)
            if not (pr + pi1 > 0.0 and pr + pi2 > 0.0):  # also catches NaN
                _fail(status, fail_cell, fail_time, r, FAIL_PRESSURE, i - NG, t[r])
                mask[r] = False
                continue
            a1n = relaxed_fraction(a1, p1, pr, g1, pi1)
            if not (a1n > 0.0 and a1n < 1.0):
                _fail(status, fail_cell, fail_time, r, FAIL_ALPHA, i - NG, t[r])
                mask[r] = False
                continue
            a2n = 1.0 - a1n
            rho = ars + arg
            u = mom / rho
            pm = mixture_pressure(a1n, ene - 0.5 * mom * u, g1, pi1, g2, pi2)
            if pm + pi1 > 0.0 and pm + pi2 > 0.0:
                p = pm
            else:
                p = pr
                skips[r] += 1
            U[A_S, i, r] = a1n
            U[ARES, i, r] = a1n * (p + g1 * pi1) / (g1 - 1.0)
            U[AREG, i, r] = a2n * (p + g2 * pi2) / (g2 - 1.0)
            rs = ars / a1n
            rg = arg / a2n
            W[W_A, i, r] = a1n
            W[W_RS, i, r] = rs
            W[W_RG, i, r] = rg
            W[W_U, i, r] = u
            W[W_P, i, r] = p
            W[W_NG, i, r] = U[NGP, i, r] / rho
            W[W_EHS, i, r] = U[EHS, i, r] / ars
            s = abs(u) + frozen_sound_speed(a1n, rs, rg, p, g1, pi1, g2, pi2)
            if s > smax[r]:
                smax[r] = s


@njit(cache=True, fastmath=FASTMATH)
def _fill_side(W, mask, inner0, inner1, ghost0, ghost1, bc, v):
    nr = W.shape[2]
    for k in range(NPRIM):
        for r in range(nr):
            if mask[r]:
                if bc == BC_TRANSMISSIVE:
                    W[k, ghost0, r] = W[k, inner0, r]
                    W[k, ghost1, r] = W[k, inner0, r]
                else:
                    W[k, ghost0, r] = W[k, inner0, r]
                    W[k, ghost1, r] = W[k, inner1, r]
    if bc == BC_WALL or bc == BC_PISTON:
        # mirror ghosts, u_ghost = 2 v - u: HLLC then gives S_M = v on the boundary face (physics.md 4.5)
        vv = v if bc == BC_PISTON else 0.0
        for r in range(nr):
            if mask[r]:
                W[W_U, ghost0, r] = 2.0 * vv - W[W_U, inner0, r]
                W[W_U, ghost1, r] = 2.0 * vv - W[W_U, inner1, r]


@njit(cache=True, fastmath=FASTMATH)
def fill_ghosts(W, mask, prm):
    """Ghost primitives for piston, wall and transmissive boundaries on the fixed grid (physics.md 4.5)."""
    nx = W.shape[1] - 2 * NG
    # left: ghost NG-1 mirrors cell NG, ghost NG-2 mirrors cell NG+1
    _fill_side(W, mask, NG, NG + 1, NG - 1, NG - 2, prm.bc_left, prm.v_left)
    last = NG + nx - 1
    _fill_side(W, mask, last, last - 1, last + 1, last + 2, prm.bc_right, prm.v_right)


@njit(cache=True, fastmath=FASTMATH)
def _half_slope(wm, w0, wp, limiter):
    """Half the limited slope of MUSCL (physics.md 4.4): minmod (0) or van Leer (1)."""
    dl = w0 - wm
    dr = wp - w0
    if dl * dr <= 0.0:
        return 0.0
    if limiter == 1:
        return dl * dr / (dl + dr)
    if abs(dl) < abs(dr):
        return 0.5 * dl
    return 0.5 * dr


@njit(cache=True, fastmath=FASTMATH)
def rhs(W, dUdt, F, ustar, div, mask, prm):
    """Semi-discrete right-hand side L(U) of the six-equation system plus the hot-spot source.

    Faces: HLLC on (first order) cell values or (second order) MUSCL-reconstructed primitives.
    Cells: conservative differences, the non-conservative alpha_s and phase-energy terms of
    physics.md 4.2, and (when enabled) the pore-wall heating beta_s Rdot 4 pi R^2 N_g of 5.5 into
    alpha_s rho_s E_hs.  ``div`` receives the face-velocity divergence (u*_{i+1/2} - u*_{i-1/2})/dx.
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = W.shape[1] - 2 * NG
    nr = W.shape[2]
    dx = prm.dx
    second = prm.order == 2
    lim = prm.limiter
    for f in range(nx + 1):
        iL = f + NG - 1
        iR = f + NG
        s_fix = math.nan
        if f == 0 and prm.bc_left != BC_TRANSMISSIVE:
            s_fix = prm.v_left if prm.bc_left == BC_PISTON else 0.0
        elif f == nx and prm.bc_right != BC_TRANSMISSIVE:
            s_fix = prm.v_right if prm.bc_right == BC_PISTON else 0.0
        for r in range(nr):
            if not mask[r]:
                continue
            aL = W[W_A, iL, r]
            rsL = W[W_RS, iL, r]
            rgL = W[W_RG, iL, r]
            uL = W[W_U, iL, r]
            pL = W[W_P, iL, r]
            nL = W[W_NG, iL, r]
            eL = W[W_EHS, iL, r]
            aR = W[W_A, iR, r]
            rsR = W[W_RS, iR, r]
            rgR = W[W_RG, iR, r]
            uR = W[W_U, iR, r]
            pR = W[W_P, iR, r]
            nR = W[W_NG, iR, r]
            eR = W[W_EHS, iR, r]
            if second:
                aL += _half_slope(W[W_A, iL - 1, r], aL, aR, lim)
                rsL += _half_slope(W[W_RS, iL - 1, r], rsL, rsR, lim)
                rgL += _half_slope(W[W_RG, iL - 1, r], rgL, rgR, lim)
                uL += _half_slope(W[W_U, iL - 1, r], uL, uR, lim)
                pL += _half_slope(W[W_P, iL - 1, r], pL, pR, lim)
                nL += _half_slope(W[W_NG, iL - 1, r], nL, nR, lim)
                eL += _half_slope(W[W_EHS, iL - 1, r], eL, eR, lim)
                # right state: cell iR reconstructed towards its left face (un-updated cell values)
                aR -= _half_slope(W[W_A, iL, r], aR, W[W_A, iR + 1, r], lim)
                rsR -= _half_slope(W[W_RS, iL, r], rsR, W[W_RS, iR + 1, r], lim)
                rgR -= _half_slope(W[W_RG, iL, r], rgR, W[W_RG, iR + 1, r], lim)
                uR -= _half_slope(W[W_U, iL, r], uR, W[W_U, iR + 1, r], lim)
                pR -= _half_slope(W[W_P, iL, r], pR, W[W_P, iR + 1, r], lim)
                nR -= _half_slope(W[W_NG, iL, r], nR, W[W_NG, iR + 1, r], lim)
                eR -= _half_slope(W[W_EHS, iL, r], eR, W[W_EHS, iR + 1, r], lim)
            fa, f1, f2, f3, f4, f5, f6, f7, f8, us = hllc_flux(aL, rsL, rgL, uL, pL, nL, eL,
                                                                aR, rsR, rgR, uR, pR, nR, eR,
                                                                g1, pi1, g2, pi2, prm.star, s_fix)
            F[0, f, r] = fa
            F[1, f, r] = f1
            F[2, f, r] = f2
            F[3, f, r] = f3
            F[4, f, r] = f4
            F[5, f, r] = f5
            F[6, f, r] = f6
            F[7, f, r] = f7
            F[8, f, r] = f8
            ustar[f, r] = us
    inv_dx = 1.0 / dx
    for j in range(nx):
        c = j + NG
        for r in range(nr):
            if not mask[r]:
                continue
            du = ustar[j + 1, r] - ustar[j, r]
            a = W[W_A, c, r]
            p = W[W_P, c, r]
            dUdt[A_S, c, r] = -(F[0, j + 1, r] - F[0, j, r] - a * du) * inv_dx
            dUdt[ARS, c, r] = -(F[ARS, j + 1, r] - F[ARS, j, r]) * inv_dx
            dUdt[ARG, c, r] = -(F[ARG, j + 1, r] - F[ARG, j, r]) * inv_dx
            dUdt[MOM, c, r] = -(F[MOM, j + 1, r] - F[MOM, j, r]) * inv_dx
            dUdt[ENE, c, r] = -(F[ENE, j + 1, r] - F[ENE, j, r]) * inv_dx
            dUdt[ARES, c, r] = -(F[ARES, j + 1, r] - F[ARES, j, r] + a * p * du) * inv_dx
            dUdt[AREG, c, r] = -(F[AREG, j + 1, r] - F[AREG, j, r] + (1.0 - a) * p * du) * inv_dx
            dUdt[NGP, c, r] = -(F[NGP, j + 1, r] - F[NGP, j, r]) * inv_dx
            heat = 0.0
            dv = du * inv_dx
            if prm.hotspot == 1 and dv < 0.0:
                # pore-wall heating only under compaction (physics.md 5.4, 5.5)
                rs = W[W_RS, c, r]
                rg = W[W_RG, c, r]
                n_pores = (a * rs + (1.0 - a) * rg) * W[W_NG, c, r]
                ag = 1.0 - a
                R = pore_radius(ag, n_pores)
                K = compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2)
                Rdot = compaction_speed(R, dv, K, ag)
                if Rdot > 0.0:
                    beta = configuration_pressure(a, rs, prm.A_B, prm.m_B, prm.n_B, prm.a0_B)
                    heat = hotspot_heating(beta, Rdot, R, n_pores)
            dUdt[EHS, c, r] = -(F[EHS, j + 1, r] - F[EHS, j, r]) * inv_dx + heat
            div[j, r] = dv


@njit(cache=True, fastmath=FASTMATH)
def axpy_stage(U, U0, dUdt, dt, mask, w0):
    """SSP-RK2 stage: U <- w0 U0 + (1 - w0) (U + dt dUdt) on interior cells of masked realizations."""
    nv = U.shape[0]
    nx = U.shape[1] - 2 * NG
    nr = U.shape[2]
    w1 = 1.0 - w0
    for k in range(nv):
        for i in range(NG, NG + nx):
            for r in range(nr):
                if mask[r]:
                    if w0 == 0.0:
                        U[k, i, r] = U[k, i, r] + dt[r] * dUdt[k, i, r]
                    else:
                        U[k, i, r] = w0 * U0[k, i, r] + w1 * (U[k, i, r] + dt[r] * dUdt[k, i, r])


def allocate_scratch(nvar, nx, nr):
    """Work arrays of one batch (allocated once, outside the time loop)."""
    return (np.zeros((nvar, nx + 1, nr)), np.zeros((nx + 1, nr)), np.zeros((nx, nr)))
