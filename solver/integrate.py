"""Time integration of a batch of realizations: CFL steps landing on output times, SSP-RK2 or Euler,
the hot-spot model and the exact per-step accumulators.  Arrays in, arrays out, no I/O.
"""
import math

import numpy as np
from numba import njit, prange

from .configuration import configuration_pressure
from .eos import hugoniot_temperature, temperature
from .flags import FASTMATH
from .hotspot import (arrhenius_rate, compaction_coefficient, compaction_speed, pore_radius,
                      pore_surface_temperature, shell_radius)
from .scheme import axpy_stage, fill_ghosts, relax_and_primitives, rhs
from .state import (ARG, ARS, ENE, F_ALPHA_S, F_E_HS, F_P, F_RATE, F_RHO, F_T_PS, F_T_S, F_U, FAIL_DT,
                    MOM, NG, NPRIM, NVAR, W_A, W_EHS, W_NG, W_P, W_RG, W_RS, W_U)

# conservative components whose totals and boundary fluxes are tracked (physics.md 9.8)
TRACKED = (ARS, ARG, MOM, ENE)


@njit(cache=True, fastmath=FASTMATH)
def hotspot_step(W, div, dt, mask, T_ps, rate, T_ig, time_above, run_above, longest_above, T_ps_max,
                 E_hs_max, prm):
    """Pore-surface temperature, rate and exact residence-time accumulators after one full step.

    T_c on the solid Hugoniot (physics.md 5.3); Rdot from the stage-averaged face divergence (5.2);
    T_ps by the bracket-safe Newton of 5.6; rate by 6.1.  time_above += dt where T_ps > T_ig and the
    longest contiguous interval is tracked per (threshold, cell, realization).
    """
    g1, pi1, g2, pi2 = prm.g1, prm.pi1, prm.g2, prm.pi2
    nx = W.shape[1] - 2 * NG
    nr = W.shape[2]
    nt = T_ig.shape[0]
    inv_lam_n = 1.0 / (prm.conductivity * prm.n_prof)
    for j in range(nx):
        c = j + NG
        for r in range(nr):
            if not mask[r]:
                continue
            a = W[W_A, c, r]
            rs = W[W_RS, c, r]
            rg = W[W_RG, c, r]
            p = W[W_P, c, r]
            rho = a * rs + (1.0 - a) * rg
            T_c = hugoniot_temperature(p, prm.p_ref, prm.rho_s_ref, g1, pi1, prm.cv1)
            Tps = T_c
            if prm.hotspot == 1:
                e_hs = W[W_EHS, c, r]
                if e_hs > E_hs_max[r]:
                    E_hs_max[r] = e_hs
                if e_hs > 0.0:
                    n_pores = rho * W[W_NG, c, r]
                    ag = 1.0 - a
                    R = pore_radius(ag, n_pores)
                    Rdot = 0.0
                    if div[j, r] < 0.0:
                        K = compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2)
                        Rdot = compaction_speed(R, div[j, r], K, ag)
                    A_h = 0.0
                    if Rdot > 0.0:
                        A_h = configuration_pressure(a, rs, prm.A_B, prm.m_B, prm.n_B, prm.a0_B) * Rdot * inv_lam_n
                    Tps, _ = pore_surface_temperature(T_c, e_hs / prm.cv1, A_h, R, shell_radius(n_pores),
                                                      prm.n_prof)
            if prm.prefactor == 0:
                Y = (1.0 - a) * rg / rho
            else:
                Y = a * rs / rho
            T_ps[j, r] = Tps
            rate[j, r] = arrhenius_rate(Tps, Y, prm.Z, prm.T_act)
            if Tps > T_ps_max[j, r]:
                T_ps_max[j, r] = Tps
            for k in range(nt):
                if Tps > T_ig[k]:
                    time_above[k, j, r] += dt[r]
                    run_above[k, j, r] += dt[r]
                    if run_above[k, j, r] > longest_above[k, j, r]:
                        longest_above[k, j, r] = run_above[k, j, r]
                else:
                    run_above[k, j, r] = 0.0


@njit(cache=True, fastmath=FASTMATH)
def record_frame(frames, kf, field_ids, W, T_ps, rate, status, prm):
    """Copy the requested fields (codes of state.py) of realizations still ok into frame ``kf``."""
    nx = W.shape[1] - 2 * NG
    nr = W.shape[2]
    for q in range(field_ids.shape[0]):
        fid = field_ids[q]
        for j in range(nx):
            c = j + NG
            for r in range(nr):
                if status[r] != 0:
                    continue
                a = W[W_A, c, r]
                rs = W[W_RS, c, r]
                if fid == F_ALPHA_S:
                    v = a
                elif fid == F_RHO:
                    v = a * rs + (1.0 - a) * W[W_RG, c, r]
                elif fid == F_U:
                    v = W[W_U, c, r]
                elif fid == F_P:
                    v = W[W_P, c, r]
                elif fid == F_T_S:
                    v = temperature(rs, W[W_P, c, r], prm.g1, prm.pi1, prm.cv1)
                elif fid == F_T_PS:
                    v = T_ps[j, r]
                elif fid == F_RATE:
                    v = rate[j, r]
                else:  # F_E_HS
                    v = W[W_EHS, c, r]
                frames[q, kf, j, r] = v


@njit(cache=True, fastmath=FASTMATH)
def _totals(U, out, nr_off, dx):
    nx = U.shape[1] - 2 * NG
    for q in range(len(TRACKED)):
        k = TRACKED[q]
        for r in range(U.shape[2]):
            s = 0.0
            for i in range(NG, NG + nx):
                s += U[k, i, r]
            out[q, nr_off + r] = s * dx


@njit(cache=True, fastmath=FASTMATH)
def integrate_block(U_all, r0, r1, times, prm, field_ids, T_ig, max_steps,
                    frames, time_above, longest_above, T_ps_max, E_hs_max, status, fail_cell, fail_time,
                    steps, skips, totals0, totals1, boundary_flux):
    """Advance realizations r0..r1-1 of ``U_all`` (NVAR, nx + 2 NG, R) from times[0] to times[-1].

    Each realization takes its own CFL step dt = cfl dx / max(|u| + c_f) (physics.md 4.4), cut so that
    it lands exactly on every output time, and is stopped (status != 0, cell and time recorded) the
    moment its state leaves the admissible set.  Outputs are written into the slices r0..r1-1 of the
    output arrays; frames of a failed realization keep their initial fill (NaN) from the failure on.
    """
    U = U_all[:, :, r0:r1].copy()
    nr = r1 - r0
    nx = U.shape[1] - 2 * NG
    dx = prm.dx
    W = np.zeros((NPRIM, U.shape[1], nr))
    U0 = np.empty_like(U)
    dUdt = np.zeros_like(U)
    F = np.zeros((NVAR, nx + 1, nr))
    ustar = np.zeros((nx + 1, nr))
    div0 = np.zeros((nx, nr))
    div1 = np.zeros((nx, nr))
    T_ps = np.zeros((nx, nr))
    rate = np.zeros((nx, nr))
    run_above = np.zeros((T_ig.shape[0], nx, nr))
    smax = np.zeros(nr)
    dt = np.zeros(nr)
    t = np.full(nr, times[0])
    land = np.zeros(nr, dtype=np.bool_)
    mask = np.ones(nr, dtype=np.bool_)
    st = np.zeros(nr, dtype=np.int32)
    fc = np.full(nr, -1, dtype=np.int64)
    ft = np.full(nr, np.nan)
    sk = np.zeros(nr, dtype=np.int64)
    ns = np.zeros(nr, dtype=np.int64)
    ta = np.zeros((T_ig.shape[0], nx, nr))
    la = np.zeros((T_ig.shape[0], nx, nr))
    tmax = np.zeros((nx, nr))
    emax = np.zeros(nr)
    bflux = np.zeros((len(TRACKED), 2, nr))

    _totals(U, totals0, r0, dx)
    relax_and_primitives(U, W, smax, mask, st, fc, ft, t, sk, prm)
    fill_ghosts(W, mask, prm)
    hotspot_step(W, div0, dt, mask, T_ps, rate, T_ig, ta, run_above, la, tmax, emax, prm)  # dt = 0: no time
    record_frame(frames, 0, field_ids, W, T_ps, rate, st, prm)
    for kf in range(1, times.shape[0]):
        target = times[kf]
        while True:
            any_step = False
            for r in range(nr):
                mask[r] = st[r] == 0 and t[r] < target
                if mask[r]:
                    any_step = True
                    if not (smax[r] > 0.0) or ns[r] >= max_steps:
                        st[r] = FAIL_DT
                        ft[r] = t[r]
                        mask[r] = False
                        continue
                    dt_cfl = prm.cfl * dx / smax[r]
                    land[r] = t[r] + dt_cfl >= target
                    dt[r] = target - t[r] if land[r] else dt_cfl
            if not any_step:
                break
            # stage 1 (both orders): U <- U + dt L(U)
            for k in range(NVAR):
                for i in range(U.shape[1]):
                    for r in range(nr):
                        if mask[r]:
                            U0[k, i, r] = U[k, i, r]
            rhs(W, dUdt, F, ustar, div0, mask, prm)
            w_stage = 1.0 if prm.order == 1 else 0.5  # weight of this stage's boundary flux
            for q in range(len(TRACKED)):
                for r in range(nr):
                    if mask[r]:
                        bflux[q, 0, r] += w_stage * dt[r] * F[TRACKED[q], 0, r]
                        bflux[q, 1, r] += w_stage * dt[r] * F[TRACKED[q], nx, r]
            axpy_stage(U, U0, dUdt, dt, mask, 0.0)
            relax_and_primitives(U, W, smax, mask, st, fc, ft, t, sk, prm)
            fill_ghosts(W, mask, prm)
            if prm.order == 2:
                # stage 2 (Heun): U <- U0/2 + (U1 + dt L(U1))/2
                rhs(W, dUdt, F, ustar, div1, mask, prm)
                for q in range(len(TRACKED)):
                    for r in range(nr):
                        if mask[r]:
                            bflux[q, 0, r] += 0.5 * dt[r] * F[TRACKED[q], 0, r]
                            bflux[q, 1, r] += 0.5 * dt[r] * F[TRACKED[q], nx, r]
                axpy_stage(U, U0, dUdt, dt, mask, 0.5)
                relax_and_primitives(U, W, smax, mask, st, fc, ft, t, sk, prm)
                fill_ghosts(W, mask, prm)
                for j in range(nx):
                    for r in range(nr):
                        if mask[r]:
                            div0[j, r] = 0.5 * (div0[j, r] + div1[j, r])
            hotspot_step(W, div0, dt, mask, T_ps, rate, T_ig, ta, run_above, la, tmax, emax, prm)
            for r in range(nr):
                if mask[r]:
                    t[r] = target if land[r] else t[r] + dt[r]
                    ns[r] += 1
        record_frame(frames, kf, field_ids, W, T_ps, rate, st, prm)
    _totals(U, totals1, r0, dx)
    for r in range(nr):
        R = r0 + r
        status[R] = st[r]
        fail_cell[R] = fc[r]
        fail_time[R] = ft[r]
        steps[R] = ns[r]
        skips[R] = sk[r]
        E_hs_max[R] = emax[r]
        for q in range(len(TRACKED)):
            boundary_flux[q, 0, R] = bflux[q, 0, r]
            boundary_flux[q, 1, R] = bflux[q, 1, r]
        for j in range(nx):
            T_ps_max[j, R] = tmax[j, r]
            for k in range(T_ig.shape[0]):
                time_above[k, j, R] = ta[k, j, r]
                longest_above[k, j, R] = la[k, j, r]
    for k in range(U.shape[0]):
        for i in range(U.shape[1]):
            for r in range(nr):
                U_all[k, i, r0 + r] = U[k, i, r]


@njit(cache=True, parallel=True)
def _integrate_parallel(U, starts, times, prm, field_ids, T_ig, max_steps, frames, time_above,
                        longest_above, T_ps_max, E_hs_max, status, fail_cell, fail_time, steps, skips,
                        totals0, totals1, boundary_flux):
    for b in prange(starts.shape[0] - 1):
        integrate_block(U, starts[b], starts[b + 1], times, prm, field_ids, T_ig, max_steps, frames,
                        time_above, longest_above, T_ps_max, E_hs_max, status, fail_cell, fail_time, steps,
                        skips, totals0, totals1, boundary_flux)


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
    threads : > 1 runs independent realization blocks on Numba threads (bits are unchanged).
    """
    U = np.ascontiguousarray(U, dtype=np.float64)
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
        status=np.zeros(nr, dtype=np.int32),
        fail_cell=np.full(nr, -1, dtype=np.int64),
        fail_time=np.full(nr, np.nan),
        steps=np.zeros(nr, dtype=np.int64),
        energy_reset_skips=np.zeros(nr, dtype=np.int64),
        totals0=np.zeros((len(TRACKED), nr)),
        totals1=np.zeros((len(TRACKED), nr)),
        boundary_flux=np.zeros((len(TRACKED), 2, nr)),
    )
    args = (times, prm, field_ids, T_ig, max_steps, out["frames"], out["time_above"], out["longest_above"],
            out["T_ps_max"], out["E_hs_max"], out["status"], out["fail_cell"], out["fail_time"], out["steps"],
            out["energy_reset_skips"], out["totals0"], out["totals1"], out["boundary_flux"])
    if threads <= 1:
        integrate_block(U, 0, nr, *args)
    else:
        import numba

        numba.set_num_threads(threads)
        size = block or max(1, math.ceil(nr / threads))
        starts = np.array(sorted(set(list(range(0, nr, size)) + [nr])), dtype=np.int64)
        _integrate_parallel(U, starts, *args)
    out["U"] = U
    return out
