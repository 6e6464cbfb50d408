"""Finite-volume kernels over one block of SIMD lanes: the fused MUSCL-HLLC-update-relaxation stage, the
relaxation pass of the initial state, and the ghost cells.

A block holds up to ``state.LANES`` realizations.  Its state is a tuple of (x, lane) arrays, one per
variable in ``state.py`` order (U[ARS][i, r]), so that every row a lane loop writes is its own allocation
(with ``flags.noalias`` LLVM then needs no run-time overlap checks).  Every kernel loops x outside and the
lanes inside, and every lane loop is branch-free (values are selected, never branched on), so LLVM
vectorises it and each realization is one SIMD lane.  Lanes that do not step (finished for this output
time, or failed) are computed like the others and their results discarded by the selects, so a
realization's bits never depend on which other realizations share its block, nor on the block's position
in the batch.

One stage (physics.md 4.2-4.4) is two sweeps.  Over the faces: at face f the face states are
reconstructed (MUSCL; the limited slope of each cell is computed once and carried to the next face) and
the HLLC flux is computed into row f of the flux arrays of the block (~0.5 MB, in the L2 cache).  Over
the cells: each is updated from its two face fluxes and relaxed at once (physics.md 4.3), in place.  The
in-place update is valid because the face sweep has read every old primitive before any cell changes, and a
cell's update reads only its own old values and its two face fluxes.  No dU/dt array, no separate
relaxation pass.  Two sweeps rather than one fused sweep: a fused sweep keeps ~60 arrays live in each loop,
and their addresses spill.

Lane loops are split where one dependency chain is too long for the out-of-order window to overlap
successive vectors (the HLLC flux, the relaxation), and fused where a loop that keeps the divider busy
(divisions and square roots) can run beside one that keeps the other units busy: the outer wave speeds
beside the reconstruction, the relaxed pressure beside the cell update.  Any change to this split must keep
the bits (tests/test_bench.py); what each form bought is in docs/performance.md.
"""
import math

import numpy as np
from numba import njit

from .configuration import configuration_constants, configuration_pressure_c
from .flags import ALLOCATING, INLINE, KERNEL
from .hotspot import ROUNDOFF_COMPRESSION, compaction_heating
from .relaxation import relaxed_pressure_e
from .finite_rate import relax_finite, relax_finite_dissipating
from .riemann import (hllc_contact, hllc_outer_waves, hllc_outer_waves_dp, hllc_star_flux, hllc_star_flux_dp,
                      hllc_upwind)
from .state import (A_S, AREG, ARES, ARG, ARS, BC_PISTON, BC_TRANSMISSIVE, BC_WALL, EHS, ENE, FAIL_ALPHA,
                    FAIL_NAN, FAIL_PRESSURE, FLOW_FINITE_RATE, INF, MOM, NG, NGP, NPRIM, NVAR, OK,
                    SOURCE_DISSIPATION, TRACKED, W_A, W_DP, W_EHS, W_INF, W_NG, W_P, W_RG, W_RS, W_U)
from .vmath import log, pick

# rows of the face-flux buffers (NFLUX arrays of (faces, lanes)): the NVAR fluxes (row A_S holds
# u* alpha_upwind, the flux of the alpha_s update) and the face velocity u*
F_USTAR = NVAR
NFLUX = NVAR + 1


@njit(**INLINE)
def face_boundary(f, nx, prm):
    """(fixed, s_fixed) of face f of nx + 1: a wall or piston face (f = 0 or nx, not transmissive) has the
    exact contact speed s_fixed (0 at a wall, the piston velocity at a piston, physics.md 4.5)."""
    if f == 0 and prm.bc_left != BC_TRANSMISSIVE:
        return True, prm.v_left if prm.bc_left == BC_PISTON else 0.0
    if f == nx and prm.bc_right != BC_TRANSMISSIVE:
        return True, prm.v_right if prm.bc_right == BC_PISTON else 0.0
    return False, 0.0


@njit(**INLINE)
def _fail(status, fail_cell, fail_time, r, code, cell, t):
    if status[r] == 0:
        status[r] = code
        fail_cell[r] = cell
        fail_time[r] = t


@njit(**INLINE)
def relax_pressure(a1, ares, areg, g1, pi1, g2, pi2):
    """The relaxed pressure of relax_cell from the phase energies, a_k b_k = (g_k - 1) a_k rho_k e_k."""
    return relaxed_pressure_e(a1, (g1 - 1.0) * ares, 1.0 - a1, (g2 - 1.0) * areg, g1, pi1, g2, pi2)


@njit(**INLINE)
def relax_cell(a1, ars, arg, mom, ene, ares, areg, g1, pi1, g2, pi2):
    """relax_cell_from with the relaxed pressure computed here (see there)."""
    pr = relax_pressure(a1, ares, areg, g1, pi1, g2, pi2)
    return relax_cell_from(a1, ars, arg, mom, ene, ares, areg, pr, g1, pi1, g2, pi2)


@njit(**INLINE)
def relax_cell_from(a1, ars, arg, mom, ene, ares, areg, pr, g1, pi1, g2, pi2):
    """Instantaneous pressure relaxation of one cell (physics.md 4.3), branch-free.

    Closed-form relaxed pressure, volume fractions alpha_k(p), then the mixture pressure from the
    conserved total energy and the phase energies reinitialised from it (energy conserved exactly).
    Where the reinitialised pressure is inadmissible the relaxed pressure is kept (``skip`` is True: the
    documented exception of 4.3).  ``pr`` is the relaxed pressure (``relax_pressure``): the time loop
    computes it in the loop of the cell update (_rk_cell), and this in a loop of its own.

    Returns
    -------
    (code, alpha_s, p, ares, areg, u, rho_s, rho_g, 1/rho, 1/(alpha_s rho_s), c_f, skip): ``code`` is OK or
    the first failed check (non-finite state, alpha_s or partial densities out of range, inadmissible
    relaxed pressure, relaxed alpha_s out of range), in that order.

    Notes
    -----
    Divisions are the slowest vector instructions (~16 cycles per 8 lanes), so the cell takes three:
    the root of the quadratic (relax_pressure); Q = 1/(D_1 D_m rho), whose products with the other two
    factors give 1/D_1 (the relaxed fraction alpha_1 = N_1/D_1), 1/D_m (the mixture pressure, written over
    the common denominator D_1) and 1/rho; and V = 1/(alpha_1 alpha_2 alpha_1 rho_1), which gives both phase
    densities and 1/(alpha_s rho_s).  The products stay far inside the double range (~1e23 in the HMX bed).
    """
    finite = (math.isfinite(a1) and math.isfinite(ares) and math.isfinite(areg) and math.isfinite(mom)
              and math.isfinite(ene))
    fractions_ok = a1 > 0.0 and a1 < 1.0 and ars > 0.0 and arg > 0.0
    ig1 = 1.0 / (g1 - 1.0)  # loop-invariant reciprocals, hoisted out of the lane loops
    ig2 = 1.0 / (g2 - 1.0)
    # a_k b_k = (g_k - 1) a_k rho_k e_k, b_k = p_k + g_k pi_k (relaxation.relaxed_pressure_e)
    ab1 = (g1 - 1.0) * ares
    pressure_ok = pr + pi1 > 0.0 and pr + pi2 > 0.0  # also catches NaN
    # relaxed fraction a1n = N1/D1 (relaxation.relaxed_fraction with a1 b1 = ab1) and the mixture pressure
    # p = [rho e - sum a_k K_k]/[sum a_k/(g_k - 1)], K_k = g_k pi_k/(g_k - 1) (relaxation.mixture_pressure),
    # with a1n = N1/D1 and a2n = 1 - a1n: p = [D1 (rho e - K2) - N1 (K1 - K2)]/[D1 ig2 + N1 (ig1 - ig2)]
    N1 = (g1 - 1.0) * a1 * pr + ab1
    D1 = g1 * (pr + pi1)
    K1 = g1 * pi1 * ig1
    K2 = g2 * pi2 * ig2
    Dm = D1 * ig2 + N1 * (ig1 - ig2)
    rho = ars + arg
    Q = 1.0 / (D1 * Dm * rho)
    inv_rho = D1 * Dm * Q
    a1n = N1 * (Dm * rho * Q)
    relaxed_ok = a1n > 0.0 and a1n < 1.0
    code = OK if relaxed_ok else FAIL_ALPHA
    code = code if pressure_ok else FAIL_PRESSURE
    code = code if fractions_ok else FAIL_ALPHA
    code = code if finite else FAIL_NAN
    a2n = 1.0 - a1n
    u = mom * inv_rho
    rho_e = ene - 0.5 * mom * u
    pm = (D1 * (rho_e - K2) - N1 * (K1 - K2)) * (D1 * rho * Q)
    reset = pm + pi1 > 0.0 and pm + pi2 > 0.0
    p = pm if reset else pr
    ares_n = a1n * (p + g1 * pi1) * ig1
    areg_n = a2n * (p + g2 * pi2) * ig2
    a12n = a1n * a2n
    V = 1.0 / (a12n * ars)
    rs = ars * (a2n * (ars * V))  # ars/a1n
    rg = arg * (a1n * (ars * V))  # arg/a2n
    inv_ars = a12n * V
    # frozen sound speed c_f^2 = sum a_k g_k (p + pi_k)/rho (riemann.frozen_sound_speed), rho = sum a_k rho_k
    cf = math.sqrt((a1n * g1 * (p + pi1) + a2n * g2 * (p + pi2)) * inv_rho)
    return code, a1n, p, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars, cf, not reset


@njit(**INLINE)
def _store_relaxed(U, W, c, j, r, m, code, a1n, p, ares, areg, u, rs, rg, inv_rho, inv_ars, cf, skip, fcode,
                   fcell, skips, max_speed, dp, finite):
    """Book-keeping of the relaxation of cell c (interior index j) in lane r, shared by relax_all and the
    time steps.

    The lane's first failure (``fcode``, ``fcell``) and its energy-reset skips are recorded.  Where the
    lane steps (``m``), has not failed yet and relaxes admissibly, the relaxed alpha_s and phase energies
    go into U (which holds the unrelaxed state otherwise), its primitives into W (which keeps the old
    primitives otherwise) and its wave speed |u| + c_f into the running maximum ``max_speed``.  ``p`` is the
    mixture stress and ``dp`` = p_s - p_g, stored only where ``finite`` (a compile-time constant at each
    call site): under instantaneous relaxation W_DP stays the exact 0 of the initial state.
    """
    prev = fcode[r]
    first_fail = prev == OK and code != OK
    fcode[r] = code if first_fail else prev
    fcell[r] = j if first_fail else fcell[r]
    ok = m and prev == OK and code == OK
    skips[r] += 1 if (ok and skip) else 0
    U[A_S][c, r] = a1n if ok else U[A_S][c, r]
    U[ARES][c, r] = ares if ok else U[ARES][c, r]
    U[AREG][c, r] = areg if ok else U[AREG][c, r]
    W[W_A][c, r] = a1n if ok else W[W_A][c, r]
    W[W_RS][c, r] = rs if ok else W[W_RS][c, r]
    W[W_RG][c, r] = rg if ok else W[W_RG][c, r]
    W[W_U][c, r] = u if ok else W[W_U][c, r]
    W[W_P][c, r] = p if ok else W[W_P][c, r]
    if finite:
        W[W_DP][c, r] = dp if ok else W[W_DP][c, r]
    W[W_NG][c, r] = U[NGP][c, r] * inv_rho if ok else W[W_NG][c, r]
    W[W_EHS][c, r] = U[EHS][c, r] * inv_ars if ok else W[W_EHS][c, r]
    W[W_INF][c, r] = U[INF][c, r] * inv_rho if ok else W[W_INF][c, r]
    s = abs(u) + cf
    max_speed[r] = s if (ok and s > max_speed[r]) else max_speed[r]


@njit(**KERNEL)
def relax_all(U, W, max_speed, mask, status, fail_cell, fail_time, t, skips, fcode, fcell, prm):
    """Relaxation pass over every interior cell, in place, then primitives and max wave speed.

    Used for the initial state; the time steps relax inside ``stage``.  Lanes with ``mask`` False are
    left unchanged; a lane whose state is inadmissible is failed (status code, first failing cell, time)
    and its cells from the failing one on are left as they were.
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = U[A_S].shape[0] - 2 * NG
    nl = U[A_S].shape[1]
    for r in range(nl):
        fcode[r] = OK
        fcell[r] = 0
        max_speed[r] = max_speed[r] if not mask[r] else 0.0
    for i in range(NG, NG + nx):
        for r in range(nl):
            ars = U[ARS][i, r]
            arg = U[ARG][i, r]
            code, a1n, p, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars, cf, skip = relax_cell(
                U[A_S][i, r], ars, arg, U[MOM][i, r], U[ENE][i, r], U[ARES][i, r], U[AREG][i, r],
                g1, pi1, g2, pi2)
            _store_relaxed(U, W, i, i - NG, r, mask[r], code, a1n, p, ares_n, areg_n, u, rs, rg, inv_rho,
                           inv_ars, cf, skip, fcode, fcell, skips, max_speed, 0.0, True)
    for r in range(nl):
        if mask[r] and fcode[r] != OK:
            _fail(status, fail_cell, fail_time, r, fcode[r], fcell[r], t[r])
            mask[r] = False


@njit(**INLINE)
def _copy_ghosts(w, inner0, inner1, ghost0, ghost1, transmissive):
    """Ghosts of one primitive: copies (transmissive) or mirror images of the interior cells."""
    nl = w.shape[1]
    for r in range(nl):
        w[ghost0, r] = w[inner0, r]
        w[ghost1, r] = w[inner0, r] if transmissive else w[inner1, r]


@njit(**INLINE)
def _fill_side(W, inner0, inner1, ghost0, ghost1, bc, v, finite):
    tr = bc == BC_TRANSMISSIVE
    _copy_ghosts(W[W_A], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_RS], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_RG], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_U], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_P], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_NG], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_EHS], inner0, inner1, ghost0, ghost1, tr)
    if finite:  # under F0 dp is 0 in every cell, ghosts included
        _copy_ghosts(W[W_DP], inner0, inner1, ghost0, ghost1, tr)
    _copy_ghosts(W[W_INF], inner0, inner1, ghost0, ghost1, tr)
    if bc == BC_PISTON:
        # the material entering through the piston face is marked: inflow_fraction = 1 (state.py)
        wf = W[W_INF]
        for r in range(wf.shape[1]):
            wf[ghost0, r] = 1.0
            wf[ghost1, r] = 1.0
    if bc == BC_WALL or bc == BC_PISTON:
        # mirror ghosts, u_ghost = 2 v - u: HLLC then gives S_M = v on the boundary face (physics.md 4.5)
        vv = v if bc == BC_PISTON else 0.0
        wu = W[W_U]
        for r in range(wu.shape[1]):
            wu[ghost0, r] = 2.0 * vv - wu[inner0, r]
            wu[ghost1, r] = 2.0 * vv - wu[inner1, r]


@njit(**KERNEL)
def fill_ghosts(W, prm):
    """Ghost primitives for piston, wall and transmissive boundaries on the fixed grid (physics.md 4.5).

    Filled for every lane: the ghosts are a function of the lane's own interior cells only.
    """
    nx = W[W_A].shape[0] - 2 * NG
    # left: ghost NG-1 mirrors cell NG, ghost NG-2 mirrors cell NG+1
    finite = prm.flow == FLOW_FINITE_RATE
    _fill_side(W, NG, NG + 1, NG - 1, NG - 2, prm.bc_left, prm.v_left, finite)
    last = NG + nx - 1
    _fill_side(W, last, last - 1, last + 1, last + 2, prm.bc_right, prm.v_right, finite)


@njit(**INLINE)
def _minmod_half(wm, w0, wp):
    """Half the minmod-limited slope of MUSCL (physics.md 4.4)."""
    dl = w0 - wm
    dr = wp - w0
    h = 0.5 * dl if abs(dl) < abs(dr) else 0.5 * dr
    return 0.0 if dl * dr <= 0.0 else h


@njit(**INLINE)
def _vanleer_half(wm, w0, wp):
    """Half the van Leer-limited slope of MUSCL (physics.md 4.4)."""
    dl = w0 - wm
    dr = wp - w0
    h = dl * dr / (dl + dr)
    return 0.0 if dl * dr <= 0.0 else h


@njit(**INLINE)
def _reconstruct(wm, w0, wp, sp, second, vanleer):
    """(left face state of the cell left of the face, right face state, half slope of the cell right of
    the face) for one primitive: cell values (first order) or MUSCL (physics.md 4.4)."""
    if second:
        h = _vanleer_half(wm, w0, wp) if vanleer else _minmod_half(wm, w0, wp)
        return wm + sp, w0 - h, h
    return wm, w0, 0.0


@njit(**INLINE)
def _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, second, vanleer, finite):
    """Face states WL, WR of every primitive at the face between cells c-1 and c, and the outer HLLC wave
    speeds there (riemann.hllc_outer_waves, into the rows FAN_RHO_L, FAN_RHO_R, FAN_SL, FAN_SR).

    MUSCL: cell c-1 is reconstructed towards its right face with its half slope ``slopes[k][1 - cur]``
    (computed at the previous face), cell c towards its left face with its half slope, computed here into
    ``slopes[k][cur]`` (used again at the next face): each slope is computed once.  ``second`` and ``vanleer``
    are constant at each call site, so one variant is compiled into each loop.  One loop over the lanes
    writes all the rows (each its own array).  ``finite`` (F2, also a constant) reconstructs dp and the gas
    pressure; under F0 dp is an exact 0, p_g = P, and its row is neither reconstructed nor written (the
    same bits: P - alpha 0 = P and P + alpha 0 = P for every admissible pressure).

    The wave speeds are computed in the same loop: their division and two square roots per lane occupy the
    divider while the other units do the reconstruction (docs/performance.md).
    """
    prev = 1 - cur
    w_a, w_rs, w_rg, w_u, w_p, w_ng, w_eh = W[W_A], W[W_RS], W[W_RG], W[W_U], W[W_P], W[W_NG], W[W_EHS]
    s_a, s_rs, s_rg, s_u, s_p = slopes[W_A], slopes[W_RS], slopes[W_RG], slopes[W_U], slopes[W_P]
    s_ng, s_eh = slopes[W_NG], slopes[W_EHS]
    w_dp, s_dp = W[W_DP], slopes[W_DP]
    w_f, s_f = W[W_INF], slopes[W_INF]
    sl, sr, rl, rr = fan[FAN_SL], fan[FAN_SR], fan[FAN_RHO_L], fan[FAN_RHO_R]
    nl = w_a.shape[1]
    for r in range(nl):
        aL, aR, s_a[cur, r] = _reconstruct(w_a[c - 1, r], w_a[c, r], w_a[c + 1, r], s_a[prev, r], second,
                                           vanleer)
        rsL, rsR, s_rs[cur, r] = _reconstruct(w_rs[c - 1, r], w_rs[c, r], w_rs[c + 1, r], s_rs[prev, r],
                                              second, vanleer)
        rgL, rgR, s_rg[cur, r] = _reconstruct(w_rg[c - 1, r], w_rg[c, r], w_rg[c + 1, r], s_rg[prev, r],
                                              second, vanleer)
        uL, uR, s_u[cur, r] = _reconstruct(w_u[c - 1, r], w_u[c, r], w_u[c + 1, r], s_u[prev, r], second,
                                           vanleer)
        WL[W_NG][r], WR[W_NG][r], s_ng[cur, r] = _reconstruct(w_ng[c - 1, r], w_ng[c, r], w_ng[c + 1, r],
                                                              s_ng[prev, r], second, vanleer)
        WL[W_EHS][r], WR[W_EHS][r], s_eh[cur, r] = _reconstruct(w_eh[c - 1, r], w_eh[c, r], w_eh[c + 1, r],
                                                                s_eh[prev, r], second, vanleer)
        WL[W_INF][r], WR[W_INF][r], s_f[cur, r] = _reconstruct(w_f[c - 1, r], w_f[c, r], w_f[c + 1, r],
                                                               s_f[prev, r], second, vanleer)
        WL[W_A][r], WL[W_RS][r], WL[W_RG][r], WL[W_U][r] = aL, rsL, rgL, uL
        WR[W_A][r], WR[W_RS][r], WR[W_RG][r], WR[W_U][r] = aR, rsR, rgR, uR
        if finite:
            # the gas pressure p_g = P - alpha_s dp is reconstructed in place of P, and P is formed at the
            # face (docs/finite_rate.md, reconstruction): p_g (p_inf = 0) has no stiffening margin, and
            # P_f - a_f dp_f from independently limited P, a, dp leaves the range of the cells' p_g where
            # |dp| >> p_g
            pgL, pgR, s_p[cur, r] = _reconstruct(w_p[c - 1, r] - w_a[c - 1, r] * w_dp[c - 1, r],
                                                 w_p[c, r] - w_a[c, r] * w_dp[c, r],
                                                 w_p[c + 1, r] - w_a[c + 1, r] * w_dp[c + 1, r], s_p[prev, r],
                                                 second, vanleer)
            dpL, dpR, s_dp[cur, r] = _reconstruct(w_dp[c - 1, r], w_dp[c, r], w_dp[c + 1, r], s_dp[prev, r],
                                                  second, vanleer)
            pL = pgL + aL * dpL
            pR = pgR + aR * dpR
            WL[W_P][r], WR[W_P][r] = pL, pR
            WL[W_DP][r], WR[W_DP][r] = dpL, dpR
            rl[r], rr[r], sl[r], sr[r] = hllc_outer_waves_dp(aL, rsL, rgL, uL, pL, dpL, aR, rsR, rgR, uR, pR,
                                                             dpR, g1, pi1, g2, pi2)
        else:
            pL, pR, s_p[cur, r] = _reconstruct(w_p[c - 1, r], w_p[c, r], w_p[c + 1, r], s_p[prev, r], second,
                                               vanleer)
            WL[W_P][r], WR[W_P][r] = pL, pR
            rl[r], rr[r], sl[r], sr[r] = hllc_outer_waves(aL, rsL, rgL, uL, pL, aR, rsR, rgR, uR, pR, g1, pi1,
                                                          g2, pi2)


@njit(**INLINE)
def _face_states(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, order, limiter, finite):
    """Face states WL, WR (NPRIM rows of lanes) at the face left of cell c and its outer wave speeds; see
    _face_states_all, of which the variant of (order, limiter, F0/F2) is run."""
    if finite:
        if order == 2:
            if limiter == 1:
                _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, True, True, True)
            else:
                _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, True, False, True)
        else:
            _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, False, False, True)
    else:
        if order == 2:
            if limiter == 1:
                _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, True, True, False)
            else:
                _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, True, False, False)
        else:
            _face_states_all(W, c, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, False, False, False)


# rows of the per-lane HLLC scratch (face_buffers), passed between the lane loops of a face
# (_face_states_all, then the three of _face_fluxes): contact speed, 1/(S_K - S_M), upwind wave speed S_K,
# star flag, rho_K*/rho_K and its logarithm, S_L, S_R, rho_L, rho_R, then the face state of the upwind
# side K (FAN_UPWIND + W_A ... FAN_UPWIND + W_EHS)
(FAN_SM, FAN_INV_SK_SM, FAN_SK, FAN_STAR, FAN_RATIO, FAN_LOG_RATIO, FAN_SL, FAN_SR, FAN_RHO_L, FAN_RHO_R,
 FAN_UPWIND) = range(11)
NFAN = FAN_UPWIND + NPRIM


@njit(**INLINE)
def _face_fluxes(WL, WR, F, fan, cur, g1, pi1, g2, pi2, hugoniot, fixed, s_fixed, finite):
    """HLLC flux of every lane through one face from the face states WL, WR and the outer wave speeds
    (rows FAN_RHO_L .. FAN_SR, from _face_states_all) into row ``cur`` of F (physics.md 4.2; riemann.hllc_flux).

    The flux is computed in three lane loops here (contact speed and upwind state, the logarithm of the
    star density ratio, star state and fluxes), with the fan kept in the scratch rows ``fan``.  In one loop the
    two divisions, the square root, the logarithm and the two exponentials form a single dependency chain
    per vector that fills the out-of-order window; in three, the chains of successive vectors overlap.  The
    result is the composition of riemann.hllc_flux, lane by lane, with the same arithmetic.

    The upwind face state is selected in the first loop (into rows FAN_UPWIND + k), where every face value but
    n_g and E_hs also feeds the contact speed, and n_g, E_hs by a bit blend (vmath.pick).  A select
    ``x if left else y`` of two loads that feed nothing else is turned by LLVM into a gather instruction;
    these forms avoid it.  ``finite`` (a compile-time constant): the upwind dp and the star fluxes of
    F2's phase pressures (riemann.hllc_star_flux_dp); under F0 the equilibrium form, without the dp row.
    """
    nl = WL[W_A].shape[0]
    sm, inv, s_upwind, star = fan[FAN_SM], fan[FAN_INV_SK_SM], fan[FAN_SK], fan[FAN_STAR]
    ratio, lg = fan[FAN_RATIO], fan[FAN_LOG_RATIO]
    # the face state of the upwind side K
    up_a, up_rs, up_rg, up_u, up_p = (fan[FAN_UPWIND + W_A], fan[FAN_UPWIND + W_RS], fan[FAN_UPWIND + W_RG],
                                      fan[FAN_UPWIND + W_U], fan[FAN_UPWIND + W_P])
    up_ng, up_eh, up_dp, up_f = (fan[FAN_UPWIND + W_NG], fan[FAN_UPWIND + W_EHS], fan[FAN_UPWIND + W_DP],
                                 fan[FAN_UPWIND + W_INF])
    sl, sr, rl, rr = fan[FAN_SL], fan[FAN_SR], fan[FAN_RHO_L], fan[FAN_RHO_R]  # written by _face_states_all
    for r in range(nl):
        aL, rsL, rgL, uL, pL = WL[W_A][r], WL[W_RS][r], WL[W_RG][r], WL[W_U][r], WL[W_P][r]
        aR, rsR, rgR, uR, pR = WR[W_A][r], WR[W_RS][r], WR[W_RG][r], WR[W_U][r], WR[W_P][r]
        sL, sR = sl[r], sr[r]
        lf, sm[r], iv = hllc_contact(rl[r], uL, pL, rr[r], uR, pR, sL, sR, fixed, s_fixed)
        inv[r] = iv
        s_upwind[r], in_star, ratio[r] = hllc_upwind(lf, uL, uR, sL, sR, iv)
        star[r] = 1.0 if in_star else 0.0
        up_a[r] = aL if lf else aR
        up_rs[r] = rsL if lf else rsR
        up_rg[r] = rgL if lf else rgR
        up_u[r] = uL if lf else uR
        up_p[r] = pL if lf else pR
        up_ng[r] = pick(lf, WL[W_NG][r], WR[W_NG][r])
        up_eh[r] = pick(lf, WL[W_EHS][r], WR[W_EHS][r])
        if finite:
            up_dp[r] = pick(lf, WL[W_DP][r], WR[W_DP][r])
        up_f[r] = pick(lf, WL[W_INF][r], WR[W_INF][r])
    for r in range(nl):
        lg[r] = log(ratio[r])
    for r in range(nl):
        if finite:
            fa, f1, f2, f3, f4, f5, f6, f7, f8, us = hllc_star_flux_dp(
                up_a[r], up_rs[r], up_rg[r], up_u[r], up_p[r], up_dp[r], up_ng[r], up_eh[r], s_upwind[r],
                star[r] > 0.0, sm[r], inv[r], ratio[r], lg[r], g1, pi1, g2, pi2, hugoniot)
        else:
            fa, f1, f2, f3, f4, f5, f6, f7, f8, us = hllc_star_flux(
                up_a[r], up_rs[r], up_rg[r], up_u[r], up_p[r], up_ng[r], up_eh[r], s_upwind[r], star[r] > 0.0,
                sm[r], inv[r], ratio[r], lg[r], g1, pi1, g2, pi2, hugoniot)
        F[A_S][cur, r] = fa
        F[ARS][cur, r] = f1
        F[ARG][cur, r] = f2
        F[MOM][cur, r] = f3
        F[ENE][cur, r] = f4
        F[ARES][cur, r] = f5
        F[AREG][cur, r] = f6
        F[NGP][cur, r] = f7
        F[EHS][cur, r] = f8
        # the tracer rides on the mass flux of the upwind side, like N_g (riemann.hllc_star_flux)
        F[INF][cur, r] = (f1 + f2) * up_f[r]
        F[F_USTAR][cur, r] = us


@njit(**INLINE)
def _rk_store(un, us, c, r, rate, dt, w0, w1, first, m):
    """SSP-RK2 combination into us[c, r] (physics.md 4.4): u + dt L with u = un[c, r] (first stage or
    Euler), or w0 un + w1 (u + dt L) with u = us[c, r] (second stage, in place); lanes with ``m`` False
    get u.  Returns the stored value."""
    u0 = un[c, r]
    u = u0 if first else us[c, r]
    v = u + dt * rate if first else w0 * u0 + w1 * (u + dt * rate)
    v = v if m else u
    us[c, r] = v
    return v


@njit(**KERNEL)
def stage_faces(W, F, slopes, WL, WR, fan, n_faces, prm):
    """The face sweep of a stage (physics.md 4.2, 4.4): at the faces f < ``n_faces`` of the grid (all nx + 1,
    or fewer where the bed beyond is at rest: integrate.rest_front), the face states
    (first-order cell values or MUSCL-reconstructed primitives of ``W``, ghosts filled) and the HLLC flux
    into row f of the flux arrays F (NFLUX rows of (faces, lanes); row F_USTAR holds the face velocity u*).

    The fluxes depend on the primitives alone (not on the step length, nor on which lanes step), so the
    face sweep of a step's first stage also gives the compaction rate of the state it starts from
    (state_divergence), which the hot-spot model of the previous step's end needs (integrate).
    slopes (NPRIM rows of (2, lanes): half slopes), WL, WR and fan (the HLLC scratch) are per-lane scratch.
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = W[W_A].shape[0] - 2 * NG
    hugoniot = prm.star == 1
    finite = prm.flow == FLOW_FINITE_RATE
    if prm.order == 2:
        # half slopes of the ghost cell left of face 0, into the "previous face" row
        _face_states(W, NG - 1, WL, WR, slopes, 1, fan, g1, pi1, g2, pi2, prm.order, prm.limiter, finite)
    for f in range(n_faces):
        cur = f % 2
        _face_states(W, f + NG, WL, WR, slopes, cur, fan, g1, pi1, g2, pi2, prm.order, prm.limiter, finite)
        fixed, s_fixed = face_boundary(f, nx, prm)
        if finite:
            if hugoniot:
                _face_fluxes(WL, WR, F, fan, f, g1, pi1, g2, pi2, True, fixed, s_fixed, True)
            else:
                _face_fluxes(WL, WR, F, fan, f, g1, pi1, g2, pi2, False, fixed, s_fixed, True)
        else:
            if hugoniot:
                _face_fluxes(WL, WR, F, fan, f, g1, pi1, g2, pi2, True, fixed, s_fixed, False)
            else:
                _face_fluxes(WL, WR, F, fan, f, g1, pi1, g2, pi2, False, fixed, s_fixed, False)


@njit(**KERNEL)
def stage_cells(Un, Us, W, w0, dt, mask, t, status, fail_cell, fail_time, max_speed, skips, div_prev, div_out, bflux,
                flux_weight, F, fan, heat, dv, fcode, fcell, stage_max_speed, beta_cache, beta_ok, heat_rate, n_cells,
                active, cell_mask, rest_speed, prm):
    """The cell sweep of one explicit stage, relaxed, from the face fluxes F of ``stage_faces`` of the
    stage's input primitives: Us = Un + dt L(Un) (``w0`` = 0: the Euler step and the first SSP-RK2 stage)
    or Us <- w0 Un + (1 - w0) (Us + dt L(Us)) in place (``w0`` = 0.5: the second, Heun, stage).

    ``Un`` is the state at the start of the step; ``W`` holds the primitives of the stage's input on entry
    and those of its output on return.  The updates are in place because every cell is updated only after
    all face fluxes have been computed, from its own old values: no third conserved buffer and no second
    primitive buffer, which keeps a block's working set inside the L2 cache.

    L(U) is the semi-discrete right-hand side of physics.md 4.2: the flux differences, the non-conservative
    alpha_s and phase-energy terms, and (when enabled) the pore-wall heating beta_s Rdot 4 pi R^2 N_g of
    5.5 into alpha_s rho_s E_hs.  Each updated cell is relaxed at once (physics.md 4.3), then the ghost
    primitives of the output are filled.

    Lanes with ``mask`` False get the stage's input (Us = Un in the first stage, unchanged in the second)
    and keep W.  A lane whose relaxed state is inadmissible is failed (status, cell, time; ``mask``
    cleared) and, as in a sequential sweep, its cells from the failing one on keep the unrelaxed update and
    the old primitives.  ``div_out`` receives the face-velocity divergence (u*_{i+1/2} - u*_{i-1/2})/dx,
    or in the second (Heun) stage its average with ``div_prev``, the divergence of the first; ``bflux``
    accumulates flux_weight dt F of the tracked components at the two boundary faces (``flux_weight``: the
    weight of this stage's flux in the step).  ``max_speed`` (lanes) is set to each stepping lane's largest
    |u| + c_f of the output state.  ``fan`` (the HLLC scratch, free once the fluxes are computed), heat, dv,
    fcode, fcell, stage_max_speed (the running maximum of the sweep) are per-lane scratch.  ``beta_cache``
    (x, lanes) holds beta_s of the primitives ``W`` in the cells j where ``beta_ok[j]`` is set (by
    ``hotspot_pass.hotspot_step``); only the first stage of a step, whose input primitives those are, reads it.
    ``heat_rate`` (x, lanes) receives the step-averaged rate of the dissipation route's hot-spot heat (J m-3 s-1;
    _update_cell_finite), untouched on the configuration route.

    Cells at rest ahead of the wave (integrate.rest_front) are not updated: lane r updates its cells
    j < ``active[r]``, the sweep runs over the cells j < ``n_cells`` (the largest ``active``), and a cell of
    lane r beyond its own range is left as it is (state, primitives, divergence, heat rate), so that a lane's
    bits do not depend on the ranges of the others.  ``rest_speed[r]`` is the largest |u| + c_f of lane r's
    cells at rest (they enter the CFL step as they would if updated); ``cell_mask`` is per-lane scratch.
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = Un[A_S].shape[0] - 2 * NG
    nl = Un[A_S].shape[1]
    inv_dx = 1.0 / prm.dx
    hot = prm.hotspot == 1
    finite = prm.flow == FLOW_FINITE_RATE
    dissipating = finite and hot and prm.source == SOURCE_DISSIPATION
    first = w0 == 0.0
    # the stage-averaged divergence of the Heun stage (a run-time flag: a literal True/False argument
    # would make Numba compile the whole stage twice)
    average_div = not first
    w1 = 1.0 - w0
    g0, dg0 = configuration_constants(prm.m_B, prm.a0_B)
    for r in range(nl):
        fcode[r] = OK
        fcell[r] = 0
        stage_max_speed[r] = 0.0
    for side in range(2):
        f = 0 if side == 0 else nx
        for q in range(len(TRACKED)):
            fk = F[TRACKED[q]]
            bq = bflux[q]
            for r in range(nl):
                b = bq[side, r]
                bq[side, r] = b + flux_weight * dt[r] * fk[f, r] if mask[r] else b
    # the cells in order, each from its two face fluxes (a failing lane keeps, as in a sequential sweep,
    # the unrelaxed update from its first failing cell on)
    for j in range(n_cells):
        for r in range(nl):
            cell_mask[r] = mask[r] and j < active[r]
        _update_cell(Un, Us, W, j + NG, j, j, j + 1, w0, w1, first, dt, cell_mask, skips,
                     div_prev, div_out, average_div, F, heat, dv, fcode, fcell, stage_max_speed, max_speed, inv_dx, hot,
                     prm.A_B, prm.m_B, prm.n_B, prm.a0_B, g0, dg0, g1, pi1, g2, pi2, beta_cache, beta_ok,
                     fan, finite, prm.mu_acc, prm.inv_tau, dissipating, prm.f_diss,
                     heat_rate)  # the HLLC scratch is free during the cell sweep
    for r in range(nl):
        if mask[r]:
            max_speed[r] = max(stage_max_speed[r], rest_speed[r])
            if fcode[r] != OK:
                _fail(status, fail_cell, fail_time, r, fcode[r], fcell[r], t[r])
                mask[r] = False
    fill_ghosts(W, prm)


@njit(**KERNEL)
def state_divergence(F, div, prm):
    """Face-velocity divergence (u*_{i+1/2} - u*_{i-1/2})/dx into ``div`` (x, lanes) from the face velocities
    F[F_USTAR] of ``stage_faces``: the compaction rate of the state whose primitives the face sweep read
    (physics.md 5.2).

    Computed from the face sweep of the first stage of the step that starts from that state (the same
    bits as that stage's own divergence), so the pore-surface temperature that uses it is a function of
    the state alone, not of the length of the step that produced it (hotspot_pass.hotspot_step).
    """
    nx = div.shape[0]
    nl = div.shape[1]
    inv_dx = 1.0 / prm.dx
    us = F[F_USTAR]
    for j in range(nx):
        for r in range(nl):
            div[j, r] = (us[j + 1, r] - us[j, r]) * inv_dx


@njit(**INLINE)
def _rk_cell(Un, Us, W, c, fl, fr, w0, w1, first, dt, mask, F, heat, inv_dx, pr_row, g1, pi1, g2, pi2, finite):
    """The semi-discrete right-hand side of cell c (physics.md 4.2) from its face fluxes F[.][fl], F[.][fr]
    and the pore-wall heating ``heat``, the RK combination into Us (_rk_store), and the relaxed pressure of
    the result into ``pr_row`` (relax_pressure), in every lane.

    The relaxed pressure (a square root and a division) is computed in this loop of loads, stores and
    additions, so that the divider works while the other units update the state.  ``finite`` (a
    compile-time constant): the phase pressures p_s = P + alpha_g dp, p_g = P - alpha_s dp of F2 in the
    non-conservative terms; under F0 both are P (dp = 0: the same bits) and dp is not loaded.
    """
    nl = dt.shape[0]
    us = F[F_USTAR]
    for r in range(nl):
        du = us[fr, r] - us[fl, r]
        a = W[W_A][c, r]
        p = W[W_P][c, r]
        dtr = dt[r]
        # semi-discrete right-hand side (physics.md 4.2) and the RK combination
        L_a = -(F[A_S][fr, r] - F[A_S][fl, r] - a * du) * inv_dx
        L_ars = -(F[ARS][fr, r] - F[ARS][fl, r]) * inv_dx
        L_arg = -(F[ARG][fr, r] - F[ARG][fl, r]) * inv_dx
        L_mom = -(F[MOM][fr, r] - F[MOM][fl, r]) * inv_dx
        L_ene = -(F[ENE][fr, r] - F[ENE][fl, r]) * inv_dx
        # alpha_k p_k d_x u with p_s = P + alpha_g dp, p_g = P - alpha_s dp
        if finite:
            dp = W[W_DP][c, r]
            p_s = p + (1.0 - a) * dp
            p_g = p - a * dp
        else:
            p_s = p
            p_g = p
        L_ares = -(F[ARES][fr, r] - F[ARES][fl, r] + a * p_s * du) * inv_dx
        L_areg = -(F[AREG][fr, r] - F[AREG][fl, r] + (1.0 - a) * p_g * du) * inv_dx
        L_ng = -(F[NGP][fr, r] - F[NGP][fl, r]) * inv_dx
        L_ehs = -(F[EHS][fr, r] - F[EHS][fl, r]) * inv_dx + heat[r]
        L_inf = -(F[INF][fr, r] - F[INF][fl, r]) * inv_dx
        m = mask[r]
        n_a = _rk_store(Un[A_S], Us[A_S], c, r, L_a, dtr, w0, w1, first, m)
        _rk_store(Un[ARS], Us[ARS], c, r, L_ars, dtr, w0, w1, first, m)
        _rk_store(Un[ARG], Us[ARG], c, r, L_arg, dtr, w0, w1, first, m)
        _rk_store(Un[MOM], Us[MOM], c, r, L_mom, dtr, w0, w1, first, m)
        _rk_store(Un[ENE], Us[ENE], c, r, L_ene, dtr, w0, w1, first, m)
        n_ares = _rk_store(Un[ARES], Us[ARES], c, r, L_ares, dtr, w0, w1, first, m)
        n_areg = _rk_store(Un[AREG], Us[AREG], c, r, L_areg, dtr, w0, w1, first, m)
        _rk_store(Un[NGP], Us[NGP], c, r, L_ng, dtr, w0, w1, first, m)
        _rk_store(Un[EHS], Us[EHS], c, r, L_ehs, dtr, w0, w1, first, m)
        _rk_store(Un[INF], Us[INF], c, r, L_inf, dtr, w0, w1, first, m)
        pr_row[r] = relax_pressure(n_a, n_ares, n_areg, g1, pi1, g2, pi2)


@njit(**INLINE)
def _update_cell(Un, Us, W, c, j, fl, fr, w0, w1, first, dt, mask, skips, div_prev, div_out, average_div, F,
                 heat, dv, fcode, fcell, stage_max_speed, max_speed, inv_dx, hot, A_B, m_B, n_B, a0_B, g0, dg0, g1,
                 pi1, g2, pi2, beta_cache, beta_ok, fan, finite, mu_acc, inv_tau, dissipating, f_diss, heat_rate):
    """Update and relax cell c of every lane from its face fluxes F[.][fl] (left) and F[.][fr] (right),
    in place in Us and W (stage); the stage's input state is Un (``first``) or Us.  ``fan`` (the HLLC
    scratch rows of lanes) is scratch.  ``finite``: the finite-rate relaxation of F2 (_update_cell_finite)
    instead of the instantaneous one, with the energy-consistent hot-spot source where ``dissipating``."""
    pr_row = fan[FAN_RATIO]
    if finite:
        _update_cell_finite(Un, Us, W, c, j, fl, fr, w0, w1, first, dt, mask, skips, div_prev, div_out,
                            average_div, F, heat, dv, fcode, fcell, stage_max_speed, max_speed, inv_dx, hot, A_B,
                            m_B, n_B, a0_B, g0, dg0, g1, pi1, g2, pi2, fan, mu_acc, inv_tau, dissipating, f_diss,
                            heat_rate)
        return
    nl = dt.shape[0]
    us = F[F_USTAR]
    noise = ROUNDOFF_COMPRESSION * inv_dx
    n_compressed = 0
    for r in range(nl):
        d = (us[fr, r] - us[fl, r]) * inv_dx
        dv[r] = d
        div_out[j, r] = 0.5 * (div_prev[j, r] + d) if average_div else d
        n_compressed += 1 if d < -noise * max_speed[r] else 0
    if hot and n_compressed > 0 and first and beta_ok[j] != 0:
        # the first stage's primitives are the ones hotspot_pass.hotspot_step saw at the end of the previous
        # step, which left beta_s of this cell in beta_cache: the same bits, without two logarithms and
        # two exponentials per lane
        for r in range(nl):
            h = compaction_heating(beta_cache[j, r], dv[r], W[W_A][c, r], W[W_P][c, r], g1, pi1, g2, pi2)
            heat[r] = h if dv[r] < -noise * max_speed[r] else 0.0
    elif hot and n_compressed > 0:
        # pore-wall heating only under compaction (physics.md 5.4, 5.5) that is not round-off
        # (hotspot.ROUNDOFF_COMPRESSION); the pass is skipped when no lane compresses
        for r in range(nl):
            a = W[W_A][c, r]
            beta = configuration_pressure_c(a, W[W_RS][c, r], A_B, m_B, n_B, a0_B, g0, dg0)
            h = compaction_heating(beta, dv[r], a, W[W_P][c, r], g1, pi1, g2, pi2)
            heat[r] = h if dv[r] < -noise * max_speed[r] else 0.0
    else:
        for r in range(nl):
            heat[r] = 0.0
    # the update goes to Us (masked lanes get the stage's input); the relaxation reads it back in a loop of
    # its own, which keeps fewer arrays live per loop.  One copy of the loop per stage kind: ``first`` is a
    # constant in each once inlined, so the first stage neither loads Us nor forms the RK average.
    if first:
        _rk_cell(Un, Us, W, c, fl, fr, w0, w1, True, dt, mask, F, heat, inv_dx, pr_row, g1, pi1, g2, pi2, False)
    else:
        _rk_cell(Un, Us, W, c, fl, fr, w0, w1, False, dt, mask, F, heat, inv_dx, pr_row, g1, pi1, g2, pi2, False)
    # relaxation (physics.md 4.3) from the relaxed pressure of _rk_cell
    for r in range(nl):
        n_a, n_ars, n_arg, n_mom = Us[A_S][c, r], Us[ARS][c, r], Us[ARG][c, r], Us[MOM][c, r]
        n_ene, n_ares, n_areg = Us[ENE][c, r], Us[ARES][c, r], Us[AREG][c, r]
        code, a1n, pn, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars, cf, skip = relax_cell_from(
            n_a, n_ars, n_arg, n_mom, n_ene, n_ares, n_areg, pr_row[r], g1, pi1, g2, pi2)
        _store_relaxed(Us, W, c, j, r, mask[r], code, a1n, pn, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars,
                       cf, skip, fcode, fcell, skips, stage_max_speed, 0.0, False)


# scratch rows of _update_cell_finite inside the HLLC scratch (free during the cell sweep; FAN_RATIO holds
# the equilibrium pressure); the last two carry the dissipating source's total energy and heat
_FR_ROWS = (FAN_SM, FAN_INV_SK_SM, FAN_SK, FAN_STAR, FAN_LOG_RATIO, FAN_SL, FAN_SR, FAN_RHO_L, FAN_RHO_R,
            FAN_UPWIND, FAN_UPWIND + 1, FAN_UPWIND + 2, FAN_UPWIND + 3, FAN_UPWIND + 4, FAN_UPWIND + 5)


@njit(**INLINE)
def _update_cell_finite(Un, Us, W, c, j, fl, fr, w0, w1, first, dt, mask, skips, div_prev, div_out,
                        average_div, F, heat, dv, fcode, fcell, stage_max_speed, max_speed, inv_dx, hot, A_B, m_B,
                        n_B, a0_B, g0, dg0, g1, pi1, g2, pi2, fan, mu_acc, inv_tau, dissipating, f_diss, heat_rate):
    """_update_cell under F2 (physics.md 1.3, docs/finite_rate.md): the update of physics.md 4.2, then
    the finite-rate relaxation over the stage (finite_rate.relax_finite), then the pore-wall heating.

    The compaction rate of the hot-spot model is the relaxation's own: over the stage,
    D alpha_s/Dt = d_alpha/(w1 dt) (w1 dt is the weight of this stage's update in the step), and
    q = D ln R_g^3/Dt = d_x u - (D alpha_s/Dt)/alpha_g (R_g^3 = 3 alpha_g/(4 pi N_g), D ln N_g/Dt = -d_x u).
    q (stage-averaged like the divergence of F0) goes to ``div_out``, from which hotspot_pass.hotspot_step
    forms Rdot = -R_g q/3: one value feeds both (physics.md 5.2, 5.5).

    The E_hs source, where q < 0 beyond round-off:
    - configuration route (``dissipating`` False): beta_s Rdot 4 pi R_g^2 N_g = -beta_s alpha_g q, with weight
      w1 dt; energy the flow does not supply (physics.md 5.5);
    - dissipation route (``dissipating``, docs/energy.md): the fraction ``f_diss`` of the solid's dissipation
      in the relaxation (finite_rate.relax_finite_dissipating), taken out of the solid's internal energy and
      the total energy, so that flow plus reservoir conserve energy exactly.  Its rate per unit volume,
      stage-averaged as q is, goes to ``heat_rate`` (x, lanes) for the surface flux of hotspot_step.
    """
    nl = dt.shape[0]
    us = F[F_USTAR]
    noise = ROUNDOFF_COMPRESSION * inv_dx
    pr_row = fan[FAN_RATIO]
    for r in range(nl):
        d = (us[fr, r] - us[fl, r]) * inv_dx
        dv[r] = d
        heat[r] = 0.0
    if first:
        _rk_cell(Un, Us, W, c, fl, fr, w0, w1, True, dt, mask, F, heat, inv_dx, pr_row, g1, pi1, g2, pi2, True)
    else:
        _rk_cell(Un, Us, W, c, fl, fr, w0, w1, False, dt, mask, F, heat, inv_dx, pr_row, g1, pi1, g2, pi2, True)
    second = not first
    n_compressed = 0
    for r in range(nl):
        if dissipating:
            code, a1n, P, dp, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars, cf, skip, da, ene_n, h = \
                relax_finite_dissipating(Us[A_S][c, r], Us[ARS][c, r], Us[ARG][c, r], Us[MOM][c, r], Us[ENE][c, r],
                                         Us[ARES][c, r], Us[AREG][c, r], Us[NGP][c, r], pr_row[r], dt[r], second,
                                         mu_acc, inv_tau, g1, pi1, g2, pi2, dv[r], W[W_A][c, r], w1 * dt[r],
                                         noise * max_speed[r], f_diss)
        else:
            code, a1n, P, dp, ares_n, areg_n, u, rs, rg, inv_rho, inv_ars, cf, skip, da = relax_finite(
                Us[A_S][c, r], Us[ARS][c, r], Us[ARG][c, r], Us[MOM][c, r], Us[ENE][c, r], Us[ARES][c, r],
                Us[AREG][c, r], Us[NGP][c, r], pr_row[r], dt[r], second, mu_acc, inv_tau, g1, pi1, g2, pi2)
            ene_n = 0.0
            h = 0.0
        fan[_FR_ROWS[0]][r] = float(code)
        fan[_FR_ROWS[1]][r] = a1n
        fan[_FR_ROWS[2]][r] = P
        fan[_FR_ROWS[3]][r] = dp
        fan[_FR_ROWS[4]][r] = ares_n
        fan[_FR_ROWS[5]][r] = areg_n
        fan[_FR_ROWS[6]][r] = u
        fan[_FR_ROWS[7]][r] = rs
        fan[_FR_ROWS[8]][r] = rg
        fan[_FR_ROWS[9]][r] = inv_rho
        fan[_FR_ROWS[10]][r] = inv_ars
        fan[_FR_ROWS[11]][r] = cf
        fan[_FR_ROWS[12]][r] = 1.0 if skip else 0.0
        fan[_FR_ROWS[13]][r] = ene_n
        fan[_FR_ROWS[14]][r] = h
        m = mask[r]
        wdt = w1 * dt[r]
        q = dv[r] - da / (wdt * (1.0 - W[W_A][c, r]))
        q = q if m else 0.0
        dv[r] = q
        d_out = 0.5 * (div_prev[j, r] + q) if average_div else q
        div_out[j, r] = d_out if m else div_out[j, r]
        n_compressed += 1 if q < -noise * max_speed[r] else 0
    if hot and n_compressed > 0 and not dissipating:
        for r in range(nl):
            a = W[W_A][c, r]
            beta = configuration_pressure_c(a, W[W_RS][c, r], A_B, m_B, n_B, a0_B, g0, dg0)
            q = dv[r]
            h = -beta * (1.0 - a) * q
            add = mask[r] and q < -noise * max_speed[r]
            e = Us[EHS][c, r]
            Us[EHS][c, r] = e + (w1 * dt[r]) * h if add else e
    if dissipating:
        # the heat moves where the relaxed state is stored (the condition of _store_relaxed), so that the
        # solid's internal energy, the total energy and the reservoir change together
        for r in range(nl):
            ok = mask[r] and fcode[r] == OK and int(fan[_FR_ROWS[0]][r]) == OK
            h = fan[_FR_ROWS[14]][r] if ok else 0.0
            Us[ENE][c, r] = fan[_FR_ROWS[13]][r] if ok else Us[ENE][c, r]
            Us[EHS][c, r] = Us[EHS][c, r] + h
            rate = h / (w1 * dt[r]) if h > 0.0 else 0.0
            hr = 0.5 * (heat_rate[j, r] + rate) if average_div else rate
            heat_rate[j, r] = hr if mask[r] else heat_rate[j, r]
    for r in range(nl):
        _store_relaxed(Us, W, c, j, r, mask[r], int(fan[_FR_ROWS[0]][r]), fan[_FR_ROWS[1]][r], fan[_FR_ROWS[2]][r],
                       fan[_FR_ROWS[4]][r], fan[_FR_ROWS[5]][r], fan[_FR_ROWS[6]][r], fan[_FR_ROWS[7]][r],
                       fan[_FR_ROWS[8]][r], fan[_FR_ROWS[9]][r], fan[_FR_ROWS[10]][r], fan[_FR_ROWS[11]][r],
                       fan[_FR_ROWS[12]][r] > 0.0, fcode, fcell, skips, stage_max_speed, fan[_FR_ROWS[3]][r], True)


@njit(**ALLOCATING)
def conserved_buffers(nxg, nl):
    """A conserved state of one lane block: NVAR separate (x, lane) arrays in ``state.py`` order."""
    return (np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)),
            np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)),
            np.zeros((nxg, nl)), np.zeros((nxg, nl)))


@njit(**ALLOCATING)
def primitive_buffers(nxg, nl):
    """Primitives of one lane block: NPRIM separate (x, lane) arrays in ``state.py`` order."""
    return (np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)),
            np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)), np.zeros((nxg, nl)),
            np.zeros((nxg, nl)))


@njit(**ALLOCATING)
def face_buffers(nx, nl):
    """Per-lane scratch of a stage: fluxes (NFLUX x (nx + 1, nl)), slopes (NPRIM x (2, nl)), face states and
    the HLLC fan (NFAN x (nl,))."""
    nf = nx + 1
    F = (np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)),
         np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)), np.zeros((nf, nl)),
         np.zeros((nf, nl)))
    slopes = (np.zeros((2, nl)), np.zeros((2, nl)), np.zeros((2, nl)), np.zeros((2, nl)), np.zeros((2, nl)),
         np.zeros((2, nl)), np.zeros((2, nl)), np.zeros((2, nl)), np.zeros((2, nl)))
    WL = (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
          np.zeros(nl), np.zeros(nl))
    WR = (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
          np.zeros(nl), np.zeros(nl))
    fan = (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
          np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
          np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl))
    return F, slopes, WL, WR, fan
