"""Time integration of a batch of realizations: CFL steps (the last one cut to land on t_end), SSP-RK2 or
Euler, the hot-spot model, frames interpolated in time at the output times, and the exact per-step
accumulators.  Arrays in, arrays out, no I/O.  The steps do not depend on the output times.

The batch is advanced in blocks of ``state.LANES`` realizations (SIMD lanes, see scheme.py), each block
from the first output time to the last with all its work arrays in cache.  Realizations never interact:
each has its own time step, its own status, its own accumulators, and its bits do not depend on the
batch it is in (block width, lane position, thread count).
"""
import math

import numpy as np
from numba import njit, prange

from .eos import hugoniot_temperature, temperature
from .flags import ALLOCATING, INLINE, KERNEL
from .hotspot import arrhenius_rate
from .hotspot_pass import hotspot_buffers, hotspot_step, rate_prefactor, reaction_rate, shell_rows
from .material import add_mass_flux, transport
from .scheme import (conserved_buffers, face_buffers, fill_ghosts, primitive_buffers, relax_all, stage_cells,
                     stage_faces, state_divergence)
from .shell import GRID_MASS, shell_buffers, shell_grid, shell_params
from .state import (A_S, AREG, ARES, ARS, BC_PISTON, EHS, ENE, F_ALPHA_S, F_E_HS, F_GAS_ENERGY, F_HOTSPOT_ENERGY,
                    F_INFLOW, F_P, F_P_G, F_P_S, F_RATE, F_RHO, F_RHO_G, F_RHO_S, F_SOLID_ENERGY, F_T_C, F_T_PS, F_T_S,
                    F_TOTAL_ENERGY, F_U, FAIL_DT, FLOW_FINITE_RATE, HOTSPOT_SHELL, LANES, NG, NPRIM, NVAR,
                    REC_BED_START, REC_HEAT_CONTENT, REC_HEAT_INPUT, REC_HEAT_OUTFLOW, REC_REACTION_HEAT,
                    REC_RUNAWAY_CELL, REC_RUNAWAY_TIME, SHELL_RECORD_ROWS, TRACKED, VECTOR_LANES, W_A, W_DP, W_EHS,
                    W_INF, W_P, W_RG, W_RS, W_U)

__all__ = ["TRACKED", "integrate", "integrate_block"]


@njit(**INLINE)
def record_rate_inputs(aux, W, T_ps, lanes, n_lanes, prm):
    """aux[0] = T_ps and aux[1] = Y (rate_prefactor) of every cell of the lanes ``lanes[0:n_lanes]``: the
    inputs of the rate frame at an output time inside a step.  That frame is Y Z exp(-T*/T_ps) of the T_ps
    and Y interpolated in time, so that the rate and T_ps frames obey the Arrhenius law together (an
    interpolated rate would not)."""
    nx = W[W_A].shape[0] - 2 * NG
    for i in range(n_lanes):
        r = lanes[i]
        for j in range(nx):
            c = j + NG
            aux[0, j, r] = T_ps[j, r]
            aux[1, j, r] = rate_prefactor(W[W_A][c, r], W[W_RS][c, r], W[W_RG][c, r], prm)


@njit(**INLINE)
def frame_value(fid, U, W, c, j, r, T_ps, prm):
    """The value of field ``fid`` (codes of state.py) in cell c (interior index j) of lane r; the energy
    densities are those of the conserved state U.

    The reaction rate Rdot_rxn = Y Z exp(-T*/T_ps) (physics.md 6.1, Y = Y_g or Y_s) is computed here from the
    T_ps and primitives of the lane's last step (``reaction_rate``), the same bits as the accumulator of
    hotspot_step at that step.
    """
    a = W[W_A][c, r]
    rs = W[W_RS][c, r]
    if fid == F_ALPHA_S:
        v = a
    elif fid == F_RHO:
        v = a * rs + (1.0 - a) * W[W_RG][c, r]
    elif fid == F_U:
        v = W[W_U][c, r]
    elif fid == F_P:
        v = W[W_P][c, r]
    elif fid == F_T_S:
        v = temperature(rs, W[W_P][c, r] + (1.0 - a) * W[W_DP][c, r], prm.g1, prm.pi1, prm.cv1)
    elif fid == F_T_PS:
        v = T_ps[j, r]
    elif fid == F_RATE:
        v = reaction_rate(a, rs, W[W_RG][c, r], T_ps[j, r], prm)
    elif fid == F_E_HS:
        v = W[W_EHS][c, r]
    elif fid == F_INFLOW:
        v = W[W_INF][c, r]
    elif fid == F_T_C:  # at the solid's pressure p_s = P + alpha_g dp
        v = hugoniot_temperature(W[W_P][c, r] + (1.0 - a) * W[W_DP][c, r], prm.p_ref, prm.rho_s_ref,
                                 prm.g1, prm.pi1, prm.cv1)
    elif fid == F_P_S:
        v = W[W_P][c, r] + (1.0 - a) * W[W_DP][c, r]
    elif fid == F_P_G:
        v = W[W_P][c, r] - a * W[W_DP][c, r]
    elif fid == F_RHO_S:
        v = rs
    elif fid == F_RHO_G:
        v = W[W_RG][c, r]
    elif fid == F_TOTAL_ENERGY:
        v = U[ENE][c, r]
    elif fid == F_SOLID_ENERGY:
        v = U[ARES][c, r]
    elif fid == F_GAS_ENERGY:
        v = U[AREG][c, r]
    else:  # F_HOTSPOT_ENERGY
        v = U[EHS][c, r]
    return v


@njit(**KERNEL)
def record_frame(frames, kf, field_ids, U, W, T_ps, status, prm, r_out, n):
    """Copy the requested fields (codes of state.py; frame_value) of lanes 0..n-1 still ok into frame
    ``kf``, realizations r_out..r_out+n-1 of ``frames``.  The frames are samples of the state at the
    output times."""
    nx = W[W_A].shape[0] - 2 * NG
    for q in range(field_ids.shape[0]):
        fid = field_ids[q]
        for j in range(nx):
            c = j + NG
            for r in range(n):
                if status[r] != 0:
                    continue
                frames[q, kf, j, r_out + r] = frame_value(fid, U, W, c, j, r, T_ps, prm)


@njit(**KERNEL)
def record_lanes(buf, field_ids, U, W, T_ps, lanes, n_lanes, prm):
    """The fields of frame_value of the lanes ``lanes[0:n_lanes]`` into buf[q, 0, j, lane]: the state at
    one end of a step that crosses an output time, for the interpolated frame (_advance_block).  Only the
    lanes whose step crosses one are recorded (each lane's values are its own: the same bits as a record
    of every lane)."""
    nx = W[W_A].shape[0] - 2 * NG
    for i in range(n_lanes):
        r = lanes[i]
        for q in range(field_ids.shape[0]):
            fid = field_ids[q]
            for j in range(nx):
                buf[q, 0, j, r] = frame_value(fid, U, W, j + NG, j, r, T_ps, prm)


@njit(**KERNEL)
def _totals(U, out, dx):
    """out[q, lane] = sum_i U[TRACKED[q], i, lane] dx over the interior cells."""
    nx = U[A_S].shape[0] - 2 * NG
    for q in range(len(TRACKED)):
        u = U[TRACKED[q]]
        for r in range(u.shape[1]):
            s = 0.0
            for i in range(NG, NG + nx):
                s += u[i, r]
            out[q, r] = s * dx


#: cells kept active beyond the last disturbed cell of a lane (rest_front).  A step of the scheme moves
#: information at most 2 cells per stage (MUSCL), so a disturbance entering these cells is seen before it
#: can reach the cells at rest.
REST_MARGIN = 8


@njit(**KERNEL)
def rest_front(W, active, speed_suffix, rest_speed, status, u_rest, first, prm):
    """Where the bed ahead of the wave is at rest (physics.md 4.7): each lane updates
    its cells j < ``active[r]``; returns the largest ``active`` over the lanes still stepping.

    A cell is disturbed where |u| > ``u_rest``.  After the lane's first step (``first``: the whole grid was
    updated, so a state that is not at rest anywhere has moved) the range is cut to the last disturbed cell
    plus REST_MARGIN; after every later step it grows where a disturbance has entered the last REST_MARGIN
    cells of the range, and never shrinks: the cells beyond it keep the state of the first step.  On that
    first call ``speed_suffix[j, r]`` (nx + 1 rows) receives the largest |u| + c_f of lane r's cells j and
    beyond (riemann.frozen_sound_speed with the phase pressures), which stay what they are; ``rest_speed[r]``
    that of the lane's cells at rest, for its CFL step (scheme.stage_cells).
    """
    nx = W[W_U].shape[0] - 2 * NG
    nl = W[W_U].shape[1]
    wu = W[W_U]
    if first:
        for r in range(nl):
            speed_suffix[nx, r] = 0.0
        for j in range(nx - 1, -1, -1):
            c = j + NG
            for r in range(nl):
                a = W[W_A][c, r]
                dp = W[W_DP][c, r]
                p_s = W[W_P][c, r] + (1.0 - a) * dp
                p_g = W[W_P][c, r] - a * dp
                rho = a * W[W_RS][c, r] + (1.0 - a) * W[W_RG][c, r]
                cf = math.sqrt((a * prm.g1 * (p_s + prm.pi1) + (1.0 - a) * prm.g2 * (p_g + prm.pi2)) / rho)
                speed_suffix[j, r] = max(speed_suffix[j + 1, r], abs(wu[c, r]) + cf)
    hi = 0
    for r in range(nl):
        if status[r] != 0:
            continue
        lo = 0 if first else max(0, active[r] - REST_MARGIN)
        last = -1
        for j in range(active[r] - 1, lo - 1, -1):
            if abs(wu[j + NG, r]) > u_rest:
                last = j
                break
        if first:
            active[r] = min(nx, last + REST_MARGIN + 1)
        elif last >= 0:
            active[r] = max(active[r], min(nx, last + REST_MARGIN + 1))
        rest_speed[r] = speed_suffix[active[r], r]
        hi = max(hi, active[r])
    return hi


@njit(**INLINE)
def _step_lengths(t, dt, mask, cross, lands_on_end, t_old, lane_status, lane_fail_time, lane_steps, max_speed,
                  k_next, times, max_steps, prm):
    """The next step of every lane (physics.md 4.4): ``mask`` (the lane steps: ok and before t_end), its CFL
    step dt = cfl dx/max(|u| + c_f), cut to land on t_end (``lands_on_end``), and ``cross``, whether the step
    passes the lane's next output time.  A lane whose wave speed is not positive or that has taken
    ``max_steps`` fails (FAIL_DT).  Returns (some lane steps, some lane crosses an output time)."""
    n_times = times.shape[0]
    t_end = times[n_times - 1]
    any_step = False
    any_cross = False
    for r in range(t.shape[0]):
        mask[r] = lane_status[r] == 0 and t[r] < t_end
        cross[r] = False
        if mask[r]:
            any_step = True
            if not (max_speed[r] > 0.0) or lane_steps[r] >= max_steps:
                lane_status[r] = FAIL_DT
                lane_fail_time[r] = t[r]
                mask[r] = False
                continue
            dt_cfl = prm.cfl * prm.dx / max_speed[r]
            lands_on_end[r] = t[r] + dt_cfl >= t_end
            dt[r] = t_end - t[r] if lands_on_end[r] else dt_cfl
            t_new = t_end if lands_on_end[r] else t[r] + dt[r]
            cross[r] = k_next[r] < n_times and times[k_next[r]] <= t_new
            any_cross = any_cross or cross[r]
            t_old[r] = t[r]
    return any_step, any_cross


@njit(**INLINE)
def _crossing_lanes(cross, lane_status, crossing):
    """The lanes whose step crosses an output time and that are ok, into ``crossing``; returns their count."""
    n_cross = 0
    for r in range(cross.shape[0]):
        if cross[r] and lane_status[r] == 0:
            crossing[n_cross] = r
            n_cross += 1
    return n_cross


@njit(**INLINE)
def _interpolate_frames(frames, R, r, k_next, times, t_old, t_new, dt, field_ids, f_old, f_new, rate_old, rate_new,
                        bflux_old, bflux, bflux_frames, prm):
    """The frames of realization R (lane r) at every output time t_k in its step from t_old to t_new: the
    linear interpolation (1 - theta) f(t_old) + theta f(t_new), theta = (t_k - t_old)/dt, between the
    fields recorded at the two ends (record_lanes); the rate frame is the Arrhenius rate of the
    interpolated T_ps and prefactor Y (record_rate_inputs).  A frame at the step's end takes its values.
    The time-integrated boundary fluxes (bflux_old at t_old, bflux at t_new) into ``bflux_frames`` likewise,
    so that a frame's domain totals and boundary integrals belong to one instant (the energy audit)."""
    n_times = times.shape[0]
    nx = f_old.shape[2]
    while k_next[r] < n_times and times[k_next[r]] <= t_new:
        kf = k_next[r]
        th = (times[kf] - t_old) / dt
        th = 1.0 if times[kf] >= t_new else th  # the frame at the step's end: its own values
        for q in range(field_ids.shape[0]):
            if field_ids[q] == F_RATE:
                for j in range(nx):
                    T_th = (1.0 - th) * rate_old[0, j, r] + th * rate_new[0, j, r]
                    Y_th = (1.0 - th) * rate_old[1, j, r] + th * rate_new[1, j, r]
                    frames[q, kf, j, R] = arrhenius_rate(T_th, Y_th, prm.Z, prm.T_act)
            else:
                for j in range(nx):
                    frames[q, kf, j, R] = (1.0 - th) * f_old[q, 0, j, r] + th * f_new[q, 0, j, r]
        for q in range(bflux.shape[0]):
            for side in range(2):
                bflux_frames[q, side, kf, R] = (1.0 - th) * bflux_old[q, side, r] + th * bflux[q, side, r]
        k_next[r] = kf + 1


# inline='always' inlines the block loop's body into integrate_block at the Numba IR level, before any
# LLVM work.  Numba re-optimizes and re-generates the machine code of every callee (stage, hotspot_step,
# ...) in each caller's module, so each level of calls between the entry point and the kernels costs a
# full compile of the kernels again.  This function has no lane loop of its own to vectorise, so it loses
# nothing by being inlined.
@njit(inline="always", **ALLOCATING)
def _advance_block(U_all, b0, n, times, prm, field_ids, T_ig, max_steps,
                   frames, time_above, longest_above, T_ps_max, E_hs_max, T_ps_int, rate_int, bed_time, status,
                   fail_cell, fail_time,
                   steps, skips, cell_updates, totals0, totals1, boundary_flux, boundary_flux_frames, sgrid, sprm,
                   material_out, shell_record):
    """Advance the lane block of realizations b0..b0+n-1 (one SIMD lane each) through every output time.

    All work arrays are allocated here, once, outside the time loop.  The block's copies of the outputs
    (one lane per realization): ta, la, run_above (time above, longest and current run above each threshold,
    physics.md 6.4), tmax (T_ps_max), emax (E_hs_max), tint, rint, btime (T_ps_int, rate_int, bed_time),
    bflux (boundary fluxes of the TRACKED components), tot (their totals), lane_status, lane_fail_cell,
    lane_fail_time, lane_steps, lane_skips (energy-reset skips).  Scratch: div_a, div_b (the stages'
    face-velocity divergences), div_h (the state's own, for T_ps), beta_c/beta_ok (beta_s of the state,
    scheme.stage_cells), heat_rate (the dissipation route's step-averaged hot-spot heat rate), dvs, heat, fcode,
    fcell, stage_max_speed (stage scratch), surface (hotspot_step), bflux_old (bflux at the start of a step
    that crosses an output time; boundary_flux_frames receives bflux at every output time).

    Carried with the solid (material.py), where the model needs them: theta (the pore shells' node excesses,
    prm.shell; grid ``sgrid``, parameters ``sprm``), mat (the material-frame accumulators, prm.material; into
    ``material_out``), transported after each step with its solid mass fluxes mflux; srec, the shell record
    (state.REC_*, into ``shell_record``).
    """
    nl = n
    nxg = U_all.shape[1]
    nx = nxg - 2 * NG
    nt = T_ig.shape[0]
    nq = len(TRACKED)
    dx = prm.dx
    second = prm.order == 2
    finite = prm.flow == FLOW_FINITE_RATE
    # conserved states: Ua at the start of a step, Ub after stage 1 and (in place) after stage 2; one
    # primitive buffer, updated in place by every stage (scheme.stage_cells)
    Ua = conserved_buffers(nxg, nl)
    Ub = conserved_buffers(nxg, nl)
    Wa = primitive_buffers(nxg, nl)
    F, slopes, WL, WR, fan = face_buffers(nx, nl)
    heat = np.zeros(nl)
    dvs = np.zeros(nl)
    fcode = np.zeros(nl, dtype=np.int64)
    fcell = np.zeros(nl, dtype=np.int64)
    stage_max_speed = np.zeros(nl)
    surface = hotspot_buffers(nl)
    beta_c = np.zeros((nx, nl))
    beta_ok = np.zeros(nx, dtype=np.int8)
    heat_rate = np.zeros((nx, nl))
    div_a = np.zeros((nx, nl))
    div_b = np.zeros((nx, nl))
    div_h = np.zeros((nx, nl))  # face-velocity divergence of the state at the end of a step (hotspot_step)
    T_ps = np.zeros((nx, nl))
    tint = np.zeros((nx, nl))
    rint = np.zeros((nx, nl))
    btime = np.zeros((nx, nl))
    residence = np.zeros(nx, dtype=np.int8)
    run_above = np.zeros((nt, nx, nl))
    ta = np.zeros((nt, nx, nl))
    la = np.zeros((nt, nx, nl))
    tmax = np.zeros((nx, nl))
    emax = np.zeros(nl)
    max_speed = np.zeros(nl)
    dt = np.zeros(nl)
    t = np.zeros(nl)
    lands_on_end = np.zeros(nl, dtype=np.bool_)
    mask = np.ones(nl, dtype=np.bool_)
    lane_status = np.zeros(nl, dtype=np.int32)
    lane_fail_cell = np.zeros(nl, dtype=np.int64)
    lane_fail_time = np.zeros(nl)
    lane_skips = np.zeros(nl, dtype=np.int64)
    lane_steps = np.zeros(nl, dtype=np.int64)
    bflux = np.zeros((nq, 2, nl))
    bflux_old = np.zeros((nq, 2, nl))
    tot = np.zeros((nq, nl))
    # carried with the solid: the shells' node excesses (prm.shell) and the material-frame accumulators
    # (prm.material: time above each threshold, peak T_ps, rate integral), each (rows, nx, lanes)
    shelled = prm.shell == HOTSPOT_SHELL
    carried = prm.material == 1
    n_nodes = sgrid.shape[1]
    theta = np.zeros((n_nodes, nx, nl)) if shelled else np.zeros((1, 1, nl))
    mat = np.zeros((nt + 2, nx, nl)) if carried else np.zeros((1, 1, nl))
    mflux = np.zeros((nx + 1, nl))
    face = np.zeros((nx + 1, nl))  # face fluxes of the transport
    node_heat = sgrid[GRID_MASS] * sprm.cv  # J/kg/K of each node's share of the shell's solid
    no_weight = np.zeros(nt + 2)
    not_counted = np.zeros(nl)
    srec = np.zeros((SHELL_RECORD_ROWS, nl))
    for r in range(nl):
        srec[REC_RUNAWAY_TIME, r] = np.nan
        srec[REC_RUNAWAY_CELL, r] = -1.0
        srec[REC_BED_START, r] = -1.0
    sscratch, slane = shell_buffers(n_nodes, nl)
    srows = shell_rows(nl)
    # the bed at rest ahead of a piston's wave is not stepped (rest_front): lane r updates its cells
    # j < active[r], the sweeps run over n_cells cells and n_faces faces (two beyond the last active cell:
    # the faces whose stencil holds a lane's active cells are always fresh)
    resting = prm.rest_tol > 0.0 and prm.bc_left == BC_PISTON and prm.bc_right != BC_PISTON
    u_rest = prm.rest_tol * abs(prm.v_left)
    active = np.full(nl, nx, dtype=np.int64)
    cell_mask = np.zeros(nl, dtype=np.bool_)
    rest_speed = np.zeros(nl)
    speed_suffix = np.zeros((nx + 1, nl)) if resting else np.zeros((1, nl))
    n_cells = nx
    n_faces = nx + 1
    block_steps = 0  # steps of the block's loop
    cell_updates_l = np.zeros(nl, dtype=np.int64)  # cells updated, summed over the lane's steps

    for k in range(NVAR):
        uk = Ua[k]
        for i in range(nxg):
            for r in range(nl):
                uk[i, r] = U_all[k, i, b0 + r]
    t[:] = times[0]
    lane_fail_cell[:] = -1
    lane_fail_time[:] = np.nan

    _totals(Ua, tot, dx)
    for q in range(nq):
        for r in range(n):
            totals0[q, b0 + r] = tot[q, r]
    relax_all(Ua, Wa, max_speed, mask, lane_status, lane_fail_cell, lane_fail_time, t, lane_skips, fcode, fcell, prm)
    fill_ghosts(Wa, prm)
    # the face sweep of the first stage of the first step, which also gives the initial state's divergence
    stage_faces(Wa, F, slopes, WL, WR, fan, n_faces, prm)
    if prm.hotspot == 1:
        state_divergence(F, div_h, prm)
    hotspot_step(Wa, div_h, dt, t, mask, T_ps, T_ig, ta, run_above, la, residence, tmax, emax, tint, rint, btime,
                 surface, max_speed, beta_c, beta_ok, heat_rate, theta, mat, srec, sgrid, sprm, sscratch, slane,
                 srows, prm)  # dt = 0
    record_frame(frames, 0, field_ids, Ua, Wa, T_ps, lane_status, prm, b0, n)
    for q in range(nq):
        for r in range(n):
            boundary_flux_frames[q, 0, 0, b0 + r] = 0.0
            boundary_flux_frames[q, 1, 0, b0 + r] = 0.0
    # the time steps do not depend on the output times: every step is the CFL step, except the last one,
    # cut to land on t_end.  A frame at an output time t_k inside a step is the linear interpolation in
    # time between the step's two states, (1 - theta) f(t_n) + theta f(t_n + dt), theta = (t_k - t_n)/dt,
    # so adding or moving output times changes no step and no accumulator (only the frames it adds).  The rate
    # frame is the Arrhenius rate of the interpolated T_ps and prefactor Y (record_rate_inputs).
    n_times = times.shape[0]
    t_end = times[n_times - 1]
    nf = field_ids.shape[0]
    f_old = np.full((nf, 1, nx, nl), np.nan)
    f_new = np.full((nf, 1, nx, nl), np.nan)
    want_rate = False
    for q in range(nf):
        want_rate = want_rate or field_ids[q] == F_RATE
    rate_old = np.full((2, nx, nl), np.nan)  # (T_ps, Y) at both ends of a step that crosses an output time
    rate_new = np.full((2, nx, nl), np.nan)
    k_next = np.ones(nl, dtype=np.int64)  # the next output time of each lane
    t_old = np.zeros(nl)
    cross = np.zeros(nl, dtype=np.bool_)
    crossing = np.zeros(nl, dtype=np.int64)  # the lanes whose step crosses an output time
    while True:
        any_step, any_cross = _step_lengths(t, dt, mask, cross, lands_on_end, t_old, lane_status, lane_fail_time,
                                            lane_steps, max_speed, k_next, times, max_steps, prm)
        if not any_step:
            break
        if any_cross:
            n_cross = _crossing_lanes(cross, lane_status, crossing)
            record_lanes(f_old, field_ids, Ua, Wa, T_ps, crossing, n_cross, prm)
            if want_rate:
                record_rate_inputs(rate_old, Wa, T_ps, crossing, n_cross, prm)
            for i in range(n_cross):
                r = crossing[i]
                for q in range(nq):
                    bflux_old[q, 0, r] = bflux[q, 0, r]
                    bflux_old[q, 1, r] = bflux[q, 1, r]
        # the face fluxes of the first stage are those of the face sweep at the end of the previous step
        if shelled or carried:
            add_mass_flux(mflux, F[ARS], 0.5 if second else 1.0, True)
        if second:
            # stage 1: U1 = U + dt L(U); stage 2 (Heun): U <- U/2 + (U1 + dt L(U1))/2 (physics.md 4.4)
            stage_cells(Ua, Ub, Wa, 0.0, dt, mask, t, lane_status, lane_fail_cell, lane_fail_time, max_speed,
                        lane_skips, div_b, div_a, bflux, 0.5, F, fan, heat, dvs, fcode, fcell, stage_max_speed, beta_c,
                        beta_ok, heat_rate, n_cells, active, cell_mask, rest_speed, prm)
            stage_faces(Wa, F, slopes, WL, WR, fan, n_faces, prm)
            if shelled or carried:
                add_mass_flux(mflux, F[ARS], 0.5, False)
            stage_cells(Ua, Ub, Wa, 0.5, dt, mask, t, lane_status, lane_fail_cell, lane_fail_time, max_speed,
                        lane_skips, div_a, div_b, bflux, 0.5, F, fan, heat, dvs, fcode, fcell, stage_max_speed, beta_c,
                        beta_ok, heat_rate, n_cells, active, cell_mask, rest_speed, prm)
            Ua, Ub = Ub, Ua
        else:
            stage_cells(Ua, Ub, Wa, 0.0, dt, mask, t, lane_status, lane_fail_cell, lane_fail_time, max_speed,
                        lane_skips, div_b, div_a, bflux, 1.0, F, fan, heat, dvs, fcode, fcell, stage_max_speed, beta_c,
                        beta_ok, heat_rate, n_cells, active, cell_mask, rest_speed, prm)
            Ua, Ub = Ub, Ua
        # the face sweep of the next step's first stage (the fluxes depend on the primitives only), which
        # also gives the new state's own divergence
        stage_faces(Wa, F, slopes, WL, WR, fan, n_faces, prm)
        # what the solid carries goes where the step's solid mass fluxes took it (Ub: the state at the start
        # of the step), before the hot-spot pass adds the step's sources
        if shelled:
            transport(theta, Ub[ARS], mflux, dt, mask, 1.0 / dx, face, srec[REC_HEAT_OUTFLOW], node_heat)
        if carried:
            transport(mat, Ub[ARS], mflux, dt, mask, 1.0 / dx, face, not_counted, no_weight)
        # T_ps of the new state from that state's own compaction rate (hotspot_step); under F2 the compaction
        # rate is the finite-rate relaxation's own, D ln R^3/Dt averaged over the step's stages as it fed the
        # E_hs source (scheme._update_cell_finite): the state alone does not carry it
        if finite:
            hotspot_step(Wa, div_b if second else div_a, dt, t, mask, T_ps, T_ig, ta, run_above, la, residence, tmax,
                         emax, tint, rint, btime, surface, max_speed, beta_c, beta_ok, heat_rate, theta, mat, srec,
                         sgrid, sprm, sscratch, slane, srows, prm)
        else:
            if prm.hotspot == 1:
                state_divergence(F, div_h, prm)
            hotspot_step(Wa, div_h, dt, t, mask, T_ps, T_ig, ta, run_above, la, residence, tmax, emax, tint, rint,
                         btime, surface, max_speed, beta_c, beta_ok, heat_rate, theta, mat, srec, sgrid, sprm,
                         sscratch, slane, srows, prm)
        for r in range(nl):
            if mask[r]:
                t[r] = t_end if lands_on_end[r] else t[r] + dt[r]
                lane_steps[r] += 1
        for r in range(nl):
            cell_updates_l[r] += active[r] if mask[r] else 0
        block_steps += 1
        if resting:
            # (a comparison, not a flag assigned True and False: Numba would type that argument as a literal
            # here, and the kernel would not be the one compile_kernels builds)
            first_step = block_steps == 1
            n_cells = rest_front(Wa, active, speed_suffix, rest_speed, lane_status, u_rest, first_step, prm)
            n_faces = min(nx, n_cells + 2) + 1
            if first_step:
                # the cells at rest keep this state in both conserved buffers
                for k in range(NVAR):
                    for i in range(nxg):
                        for r in range(nl):
                            Ub[k][i, r] = Ua[k][i, r]
        if any_cross:
            # the lanes that crossed and are still ok (a lane failed in this step keeps its frames' NaN)
            n_cross = _crossing_lanes(cross, lane_status, crossing)
            record_lanes(f_new, field_ids, Ua, Wa, T_ps, crossing, n_cross, prm)
            if want_rate:
                record_rate_inputs(rate_new, Wa, T_ps, crossing, n_cross, prm)
            for i in range(n_cross):
                r = crossing[i]
                if r < n:  # not a padding lane
                    _interpolate_frames(frames, b0 + r, r, k_next, times, t_old[r], t[r], dt[r], field_ids, f_old,
                                        f_new, rate_old, rate_new, bflux_old, bflux, boundary_flux_frames, prm)
    _totals(Ua, tot, dx)
    if shelled:
        for j in range(nx):
            c = j + NG
            for r in range(nl):
                content = 0.0
                for k in range(n_nodes):
                    content += node_heat[k] * theta[k, j, r]
                srec[REC_HEAT_CONTENT, r] += Wa[W_A][c, r] * Wa[W_RS][c, r] * content * dx
    for r in range(n):
        R = b0 + r
        for q in range(SHELL_RECORD_ROWS):
            shell_record[q, R] = srec[q, r]
        if carried:
            for k in range(nt + 2):
                for j in range(nx):
                    material_out[k, j, R] = mat[k, j, r]
        status[R] = lane_status[r]
        fail_cell[R] = lane_fail_cell[r]
        fail_time[R] = lane_fail_time[r]
        steps[R] = lane_steps[r]
        skips[R] = lane_skips[r]
        cell_updates[R] = cell_updates_l[r]
        E_hs_max[R] = emax[r]
        for q in range(nq):
            totals1[q, R] = tot[q, r]
            boundary_flux[q, 0, R] = bflux[q, 0, r]
            boundary_flux[q, 1, R] = bflux[q, 1, r]
        for j in range(nx):
            T_ps_max[j, R] = tmax[j, r]
            T_ps_int[j, R] = tint[j, r]
            rate_int[j, R] = rint[j, r]
            bed_time[j, R] = btime[j, r]
            for k in range(nt):
                time_above[k, j, R] = ta[k, j, r]
                longest_above[k, j, R] = la[k, j, r]
    for k in range(NVAR):
        uk = Ua[k]
        for i in range(nxg):
            for r in range(n):
                U_all[k, i, b0 + r] = uk[i, r]


@njit(**ALLOCATING)
def integrate_block(U_all, r0, r1, times, prm, field_ids, T_ig, max_steps,
                    frames, time_above, longest_above, T_ps_max, E_hs_max, T_ps_int, rate_int, bed_time, status,
                    fail_cell, fail_time,
                    steps, skips, cell_updates, totals0, totals1, boundary_flux, boundary_flux_frames, sgrid, sprm,
                    material_out, shell_record):
    """Advance realizations r0..r1-1 of ``U_all`` (NVAR, nx + 2 NG, R) from times[0] to times[-1].

    Each realization takes its own CFL step dt = cfl dx / max(|u| + c_f) (physics.md 4.4), the last one
    cut to land exactly on times[-1]; a frame at an output time inside a step is the linear interpolation
    in time between the two states of that step (_advance_block), so the output times change no step, no
    accumulator and no bit of the solution.  A realization is stopped (status != 0, cell and time recorded) the
    moment its state leaves the admissible set.  Outputs are written into the slices r0..r1-1 of the
    output arrays; frames of a failed realization keep their initial fill (NaN) from the failure on.

    The realizations are advanced LANES at a time; the last block takes what is left (no padding: a
    lane's bits do not depend on the block width, state.py).
    """
    for b0 in range(r0, r1, LANES):
        _advance_block(U_all, b0, min(LANES, r1 - b0), times, prm, field_ids, T_ig, max_steps, frames,
                       time_above, longest_above, T_ps_max, E_hs_max, T_ps_int, rate_int, bed_time, status,
                       fail_cell, fail_time, steps, skips, cell_updates,
                       totals0, totals1, boundary_flux, boundary_flux_frames, sgrid, sprm, material_out, shell_record)


@njit(cache=True, parallel=True)
def _integrate_parallel(U, starts, times, prm, field_ids, T_ig, max_steps, frames, time_above,
                        longest_above, T_ps_max, E_hs_max, T_ps_int, rate_int, bed_time, status, fail_cell,
                        fail_time, steps, skips, cell_updates,
                        totals0, totals1, boundary_flux, boundary_flux_frames, sgrid, sprm, material_out,
                        shell_record):
    for b in prange(starts.shape[0] - 1):
        integrate_block(U, starts[b], starts[b + 1], times, prm, field_ids, T_ig, max_steps, frames,
                        time_above, longest_above, T_ps_max, E_hs_max, T_ps_int, rate_int, bed_time, status,
                        fail_cell, fail_time, steps,
                        skips, cell_updates, totals0, totals1, boundary_flux, boundary_flux_frames, sgrid, sprm,
                        material_out, shell_record)


def integrate(U, times, prm, field_ids, T_ig, threads=1, block=None, max_steps=10_000_000):
    """Integrate a batch; returns a dict of numpy arrays (realization axis last).

    Parameters
    ----------
    U : ndarray (NVAR, nx + 2 NG, R), the initial conserved state in pressure equilibrium; overwritten
        with the final state.
    times : output times (s), times[0] = start.
    prm : solver.params.Params.
    field_ids : int array of field codes (state.F_*) stored per frame.
    T_ig : thresholds (K) of the residence-time accumulators.
    threads : > 1 runs independent realization blocks on Numba threads (bits are unchanged); capped at
        the number of threads Numba was started with.
    block : realizations per threaded work item (default: equal items of at most LANES realizations,
        rounded up to whole vectors, a multiple of ``threads`` of them; handed out one at a time).

    The batch is padded to whole SIMD vectors (state.VECTOR_LANES) with copies of its last realization;
    the copies are dropped from every output.

    Besides the frames and the Eulerian accumulators the result holds the shell record (``shell_outputs``:
    runaway time, cell and first bed cell; the shell audit in J m-2; NaN/-1/0 under the closure) and the
    material-frame accumulators ``material_time_above`` (n_T_ig, nx, R; s), ``material_T_ps_max`` (nx, R; K)
    and ``material_rate_int`` (nx, R; 1), zero unless prm.material (physics.md 6.8).
    """
    U_in = np.ascontiguousarray(U, dtype=np.float64)
    n_real = U_in.shape[2]
    # pad the batch with copies of its last realization to a multiple of VECTOR_LANES, so that no lane runs
    # in the scalar remainder of a lane loop (several times the cost of a vector lane).  A lane's bits do not
    # depend on its block (state.LANES), and the copies are dropped from every output.
    pad = (-n_real) % VECTOR_LANES
    U = np.concatenate([U_in, np.repeat(U_in[:, :, -1:], pad, axis=2)], axis=2) if pad else U_in
    nr = U.shape[2]
    nx = U.shape[1] - 2 * NG
    times = np.asarray(times, dtype=np.float64)
    field_ids = np.asarray(field_ids, dtype=np.int64)
    T_ig = np.asarray(T_ig, dtype=np.float64)
    out = dict(
        frames=np.full((field_ids.shape[0], times.shape[0], nx, nr), np.nan),
        time_above=np.zeros((T_ig.shape[0], nx, nr)),
        longest_above=np.zeros((T_ig.shape[0], nx, nr)),
        T_ps_max=np.zeros((nx, nr)),
        E_hs_max=np.zeros(nr),
        T_ps_int=np.zeros((nx, nr)),
        rate_int=np.zeros((nx, nr)),
        bed_time=np.zeros((nx, nr)),
        status=np.zeros(nr, dtype=np.int32),
        fail_cell=np.full(nr, -1, dtype=np.int64),
        fail_time=np.full(nr, np.nan),
        steps=np.zeros(nr, dtype=np.int64),
        energy_reset_skips=np.zeros(nr, dtype=np.int64),
        cell_updates=np.zeros(nr, dtype=np.int64),
        totals0=np.zeros((len(TRACKED), nr)),
        totals1=np.zeros((len(TRACKED), nr)),
        boundary_flux=np.zeros((len(TRACKED), 2, nr)),
        boundary_flux_frames=np.full((len(TRACKED), 2, times.shape[0], nr), np.nan),
    )
    n_T = T_ig.shape[0]
    material = np.zeros((n_T + 2, nx, nr))
    record = np.zeros((SHELL_RECORD_ROWS, nr))
    sgrid, sprm = shell_model(prm)
    args = (times, prm, field_ids, T_ig, max_steps, out["frames"], out["time_above"], out["longest_above"],
            out["T_ps_max"], out["E_hs_max"], out["T_ps_int"], out["rate_int"], out["bed_time"], out["status"],
            out["fail_cell"], out["fail_time"], out["steps"],
            out["energy_reset_skips"], out["cell_updates"], out["totals0"], out["totals1"], out["boundary_flux"],
            out["boundary_flux_frames"], sgrid, sprm, material, record)
    import numba

    threads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    if block:
        size = int(block)
    else:
        # equal work items of at most LANES realizations, as many as a multiple of the thread count
        n_items = -(-nr // LANES)
        n_items = -(-n_items // threads) * threads
        size = max(1, -(-nr // n_items))
        size = -(-size // VECTOR_LANES) * VECTOR_LANES  # whole vectors per work item
    if threads <= 1 or nr <= size:
        integrate_block(U, 0, nr, *args)
    else:
        numba.set_num_threads(threads)
        starts = np.array(sorted(set(list(range(0, nr, size)) + [nr])), dtype=np.int64)
        # work items are handed out one at a time: blocks whose realizations need more steps (or fail
        # early) do not leave a thread idle
        with numba.parallel_chunksize(1):
            _integrate_parallel(U, starts, *args)
    out.update(shell_outputs(record))
    out["material_time_above"] = material[:n_T]
    out["material_T_ps_max"] = material[n_T]
    out["material_rate_int"] = material[n_T + 1]
    if pad:
        U_in[...] = U[:, :, :n_real]
        out = {k: v[..., :n_real] for k, v in out.items()}
    out["U"] = U_in
    return out


def shell_model(prm):
    """(grid, ShellParams) of the pore shells (docs/hotspot_shell.md 2.4, 3.1): ``prm.shell_nodes`` nodes
    clustered by ``prm.shell_stretch``, the solid's conductivity, reference density and heat capacity, the heat
    of reaction ``prm.heat`` and the Arrhenius constants; a 3-node grid under the closure (not used)."""
    n = int(prm.shell_nodes) if prm.shell == HOTSPOT_SHELL else 3
    grid = shell_grid(n, float(prm.shell_stretch) if prm.shell == HOTSPOT_SHELL else 1.0)
    return grid, shell_params(prm.conductivity, prm.rho_s_ref, prm.cv1, prm.heat, prm.Z, prm.T_act)


def shell_outputs(record):
    """The named per-realization outputs of the shell record (state.REC_* rows of (rows, R))."""
    return dict(runaway_time=record[REC_RUNAWAY_TIME].copy(),
                runaway_cell=record[REC_RUNAWAY_CELL].astype(np.int64),
                runaway_bed_start=record[REC_BED_START].astype(np.int64),
                shell_heat_input=record[REC_HEAT_INPUT].copy(), reaction_heat=record[REC_REACTION_HEAT].copy(),
                shell_heat_content=record[REC_HEAT_CONTENT].copy(),
                shell_heat_outflow=record[REC_HEAT_OUTFLOW].copy())


def compile_kernels(prm, part, n_thresholds=1, n_fields=1):
    """Compile (or load from the Numba cache) the kernels of the time loop outside it, so that two
    processes can share a cold compile (pipeline.perf.bench.warm_up).

    Numba compiles each kernel called by integrate_block in its own module first; building them here with
    the argument types they have inside integrate_block lets integrate_block load them from the cache.
    ``part`` = "stage" (scheme.stage_faces and stage_cells, the largest, and the ghost cells they call) or
    "others" (the hot-spot pass, the initial relaxation, frames, totals and the buffer constructors).  The arrays are a
    tiny, meaningless state: only the types matter (results are discarded; no Python exception can arise,
    error_model="numpy").
    """
    nl, nx = 2, 4
    nxg = nx + 2 * NG
    f = lambda *shape: np.zeros(shape)  # noqa: E731 (float64, C order: the types of the buffers inside)
    U = tuple(f(nxg, nl) + 0.5 for _ in range(NVAR))
    W = tuple(f(nxg, nl) + 0.5 for _ in range(NPRIM))
    mask = np.zeros(nl, dtype=np.bool_)
    status = np.zeros(nl, dtype=np.int32)
    ints = [np.zeros(nl, dtype=np.int64) for _ in range(4)]  # fail_cell, skips, fcode, fcell
    beta_ok = np.zeros(nx, dtype=np.int8)
    if part == "stage":
        F, slopes, WL, WR, fan = face_buffers(nx, nl)
        stage_faces(W, F, slopes, WL, WR, fan, nx + 1, prm)
        stage_cells(U, tuple(f(nxg, nl) for _ in range(NVAR)), W, 0.0, f(nl), mask, f(nl), status, ints[0],
                    f(nl), f(nl), ints[1], f(nx, nl), f(nx, nl), f(len(TRACKED), 2, nl), 0.5, F, fan, f(nl), f(nl),
                    ints[2], ints[3], f(nl), f(nx, nl), beta_ok, f(nx, nl), nx, np.full(nl, nx, dtype=np.int64),
                    mask.copy(), f(nl), prm)
        return
    conserved_buffers(nxg, nl)
    primitive_buffers(nxg, nl)
    sgrid, sprm = shell_model(prm)
    sscratch, slane = shell_buffers(sgrid.shape[1], nl)
    hotspot_step(W, f(nx, nl), f(nl), f(nl), mask, f(nx, nl), f(n_thresholds), f(n_thresholds, nx, nl),
                 f(n_thresholds, nx, nl), f(n_thresholds, nx, nl), beta_ok.copy(), f(nx, nl), f(nl), f(nx, nl),
                 f(nx, nl), f(nx, nl), hotspot_buffers(nl), f(nl), f(nx, nl), beta_ok, f(nx, nl),
                 f(sgrid.shape[1], nx, nl), f(n_thresholds + 2, nx, nl), f(SHELL_RECORD_ROWS, nl), sgrid, sprm,
                 sscratch, slane, shell_rows(nl), prm)
    transport(f(1, nx, nl), f(nxg, nl), f(nx + 1, nl), f(nl), mask, 1.0, f(nx + 1, nl), f(nl), f(1))
    rest_front(W, ints[0], f(nx + 1, nl), f(nl), status, 0.0, True, prm)
    F, slopes, WL, WR, fan = face_buffers(nx, nl)
    state_divergence(F, f(nx, nl), prm)
    relax_all(U, W, f(nl), mask, status, ints[0], f(nl), f(nl), ints[1], ints[2], ints[3], prm)
    fill_ghosts(W, prm)
    record_frame(f(n_fields, 1, nx, nl), 0, np.zeros(n_fields, dtype=np.int64), U, W, f(nx, nl), status, prm, 0,
                 nl)
    record_lanes(f(n_fields, 1, nx, nl), np.zeros(n_fields, dtype=np.int64), U, W, f(nx, nl), ints[0], 0, prm)
    _totals(U, f(len(TRACKED), nl), 1.0)
