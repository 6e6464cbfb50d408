"""The hot-spot pass of the time loop: the pore-surface model evaluated over every cell of a lane block at the
end of each step, and the exact per-step accumulators (physics.md 5, 6.4).

The pore-surface temperature comes from the algebraic closure of physics.md 5.6 (``hotspot.py``: the flux
balance and the energy constraint, solved by a bracket-safe Newton) or, with ``Params.shell``, from the heat
equation in each pore's solid shell (``shell.py``, docs/hotspot_shell.md), whose node excesses are carried with
the solid (``material.py``).  The residence, peak and rate accumulators are Eulerian (per cell) and, with
``Params.material``, also carried with the solid (physics.md 6.8).
"""
import math

import numpy as np
from numba import njit

from .configuration import clipped_log_one_minus, configuration_constants, configuration_pressure_log
from .eos import hugoniot_temperature
from .flags import ALLOCATING, INLINE, KERNEL
from .hotspot import (FOUR_PI, NEWTON_MAX_ITER, NEWTON_RTOL, ROUNDOFF_COMPRESSION, THIRD, arrhenius_rate,
                      newton_step, pore_geometry_log, radius_rate_factor, surface_setup)
from .shell import shell_coordinates, shell_step, surface_flux_heating
from .vmath import log
from .state import (BED_FRACTION, FLOW_FINITE_RATE, HOTSPOT_SHELL, NG, REC_BED_START, REC_HEAT_INPUT,
                    REC_REACTION_HEAT, REC_RUNAWAY_CELL, REC_RUNAWAY_TIME, SOURCE_DISSIPATION, W_A, W_DP, W_EHS,
                    W_INF, W_NG, W_P, W_RG, W_RS)

# rows of the per-lane pore-surface scratch of hotspot_step (physics.md 5.2, 5.6): the core temperature T_c,
# T_ps, the pore radius R and the outer shell radius R_e, the collapse speed Rdot = max(0, -DR/Dt), A_h of
# T_ps = T_c + A_h L, the layer thickness L (Newton iterate), c = 3 A_h/V3 of the flux balance, whether the lane
# still iterates, whether it takes the Newton root (not the filled shell), and V3 (hotspot.pore_geometry_log)
(ROW_T_C, ROW_T_PS, ROW_PORE_RADIUS, ROW_SHELL_RADIUS, ROW_COLLAPSE_SPEED, ROW_A_H, ROW_LAYER, ROW_NEWTON_C,
 ROW_ITERATING, ROW_USE_NEWTON, ROW_V3, ROW_RATE) = range(12)
SURFACE_ROWS = 12
# (ROW_RATE: the reaction rate of the step's bed material, 0 elsewhere, for the material-frame accumulators)
# rows of the per-lane shell scratch (shell_rows): the step's hot-spot heat per unit solid mass (J/kg), the
# shell coordinates rho3 = R^3/V3 and v23 = V3^(-2/3), the rate prefactor y (1: the solid's own rate), the
# step's reaction heat (J/kg) and the runaway flag of shell.shell_step
SHELL_HEAT, SHELL_RHO3, SHELL_V23, SHELL_Y, SHELL_REACTED, SHELL_RUNAWAY = range(6)


@njit(**ALLOCATING)
def hotspot_buffers(nl):
    """Per-lane scratch of hotspot_step: SURFACE_ROWS separate (nl,) arrays (rows ROW_*)."""
    return (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl),
            np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl))


@njit(**ALLOCATING)
def shell_rows(nl):
    """Per-lane scratch of the shell pass: six separate (nl,) arrays (rows SHELL_*), the prefactor row at 1."""
    return (np.zeros(nl), np.zeros(nl), np.zeros(nl), np.ones(nl), np.zeros(nl), np.zeros(nl))


@njit(**INLINE)
def rate_prefactor(a, rs, rg, prm):
    """Y of the Arrhenius rate (physics.md 6.1): Y_g (prefactor 0) or Y_s, from a cell's primitives."""
    rho = a * rs + (1.0 - a) * rg
    return (1.0 - a) * rg / rho if prm.prefactor == 0 else a * rs / rho


@njit(**INLINE)
def reaction_rate(a, rs, rg, T_ps, prm):
    """Rdot = Y Z exp(-T*/T_ps) (physics.md 6.1), Y = Y_g (prefactor 0) or Y_s, from a cell's primitives."""
    return arrhenius_rate(T_ps, rate_prefactor(a, rs, rg, prm), prm.Z, prm.T_act)


@njit(**INLINE)
def accumulate_residence(j, T_ps, dt, mask, T_ig, time_above, run_above, longest_above):
    """Exact per-step residence accumulators of cell ``j`` for every threshold (physics.md 6.4).

    time_above += dt where T_ps > T_ig (the step's end value decides the step); run_above is the current
    contiguous time above and longest_above its maximum, so a single hot passage and several separate ones
    are told apart.  Lanes whose ``mask`` is False are left untouched.
    """
    for k in range(T_ig.shape[0]):
        thr = T_ig[k]
        for r in range(T_ps.shape[0]):
            m = mask[r]
            above = T_ps[r] > thr
            ta = time_above[k, j, r]
            ra = run_above[k, j, r]
            la = longest_above[k, j, r]
            ra_up = ra + dt[r]
            time_above[k, j, r] = ta + dt[r] if (m and above) else ta
            run_above[k, j, r] = (ra_up if above else 0.0) if m else ra
            longest_above[k, j, r] = ra_up if (m and above and ra_up > la) else la


@njit(**KERNEL)
def hotspot_step(W, div, dt, t, mask, T_ps, T_ig, time_above, run_above, longest_above, residence, T_ps_max,
                 E_hs_max, T_ps_int, rate_int, bed_time, surface, max_speed, beta_cache, beta_ok, heat_rate, theta,
                 material, record, sgrid, sprm, sscratch, slane, srows, prm):
    """Pore-surface temperature of the state W and the exact per-step accumulators of the step of length
    ``dt`` that ended in it.

    T_c on the solid Hugoniot (physics.md 5.3); Rdot from ``div``, the face-velocity divergence of the
    state W itself (scheme.state_divergence; physics.md 5.2), so that T_ps is a function of the state and
    not of the step that led to it: a step shortened to land on an output time gives the T_ps that any
    other step to the same state gives.  (With the stage-averaged divergence of the step, T_ps at the end
    of a step depended on its length: in a captured front the second-stage divergence of U^n + dt L(U^n)
    moves with dt, which made T_ps at every saved frame, the end of a shortened step, up to tens of K off.)
    The E_hs source uses each stage's own divergence (scheme.stage_cells); the divergence of W is the one the
    first stage of the next step heats with, so the flux balance and the energy constraint of 5.5 see the
    same source at the same instant.

    Accumulators (the rectangle rule with the step's end value, as for time_above), only in cells that
    hold bed material (inflow_fraction < state.BED_FRACTION at the end of the step; physics.md 6.4):
    T_ps_int += dt T_ps, rate_int += dt Rdot (the time integral of the rate, dimensionless: the reaction
    progress a cell would reach without depletion), bed_time += dt; T_ps_max, E_hs_max and the residence
    accumulators count bed material only (injected material counts as below every threshold).

    T_ps by the bracket-safe Newton of 5.6 (_surface_temperatures).  time_above += dt where T_ps > T_ig and
    the longest contiguous interval is tracked per (threshold, cell, realization).  Only lanes with ``mask``
    True change.  ``surface`` (SURFACE_ROWS arrays of lanes, rows ROW_*) is scratch.  The radii, Rdot and
    beta_s pass runs only in cells where some lane has E_hs > 0, the Newton pass only where some lane needs
    it, the residence pass only where ``residence`` (int8 per cell) says it can change something: skipping
    a pass changes no lane's value.  beta_s of the cells where it was computed is left in ``beta_cache``
    (flagged in ``beta_ok``) for the first stage of the next step, which starts from these primitives
    (scheme.stage_cells).  The reaction rate Rdot_rxn (physics.md 6.1) of every cell enters rate_int at
    every step; the rate frames are computed where they are recorded (record_frame, _advance_block).
    On the dissipation route (docs/energy.md) the surface flux is the reservoir's heat rate ``heat_rate``
    (J m-3 s-1, scheme._update_cell_finite) over the pore surface 4 pi R^2 N_g, instead of beta_s Rdot.

    With ``prm.shell`` (state.HOTSPOT_SHELL) T_ps is the surface node of the pore shell's heat equation
    instead (_shell_pass, docs/hotspot_shell.md 8): ``theta`` (N, nx, lanes) holds the node excesses, already
    carried with the solid over the step (material.transport), heated here by the same surface flux the closure
    uses, over the step's dt; ``record`` (state.SHELL_RECORD_ROWS, lanes) takes the first runaway (the start
    time ``t`` of the step, the cell, the first bed cell) and the audit sums; sgrid, sprm, sscratch, slane are the
    shell's grid, parameters and scratch, ``srows`` the rows SHELL_*.  With ``prm.material`` the rows of
    ``material`` (n_T_ig + 2, nx, lanes; carried with the solid likewise) receive the step's increments of
    the material-frame accumulators (_material_sources).
    """
    nx = W[W_A].shape[0] - 2 * NG
    inv_lam_n = 1.0 / (prm.conductivity * prm.n_prof)
    noise = ROUNDOFF_COMPRESSION / prm.dx
    hot = prm.hotspot == 1
    finite = prm.flow == FLOW_FINITE_RATE
    dissipating = finite and prm.source == SOURCE_DISSIPATION
    g0, dg0 = configuration_constants(prm.m_B, prm.a0_B)
    T_low = math.inf  # the lowest threshold
    for k in range(T_ig.shape[0]):
        T_low = T_ig[k] if T_ig[k] < T_low else T_low
    shelled = prm.shell == HOTSPOT_SHELL
    carried = prm.material == 1
    for j in range(nx):
        c = j + NG
        n_hot = _core_temperatures(W, c, surface, E_hs_max, mask, hot, prm)
        if shelled:
            # a cell's shells are stepped where some lane has hot-spot heat, a heated shell carried in, or a
            # core hot enough to react (T_c >= T_off); elsewhere the step would leave theta = 0 exactly, so
            # skipping it changes no lane's bits
            if n_hot == 0:
                T_c = surface[ROW_T_C]
                for r in range(W[W_A].shape[1]):
                    n_hot += 1 if (theta[0, j, r] > 0.0 or T_c[r] >= sprm.T_off) else 0
            beta_ok[j] = 1 if n_hot > 0 else 0
            if n_hot > 0:
                _collapse(W, c, j, div, surface, beta_cache, max_speed, noise, inv_lam_n, finite, dissipating,
                          heat_rate, g0, dg0, prm)
                _shell_pass(W, c, j, dt, t, mask, surface, beta_cache, heat_rate, dissipating, theta, record, sgrid,
                            sprm, sscratch, slane, srows, prm)
        else:
            beta_ok[j] = 1 if n_hot > 0 else 0
            if n_hot > 0:
                _collapse(W, c, j, div, surface, beta_cache, max_speed, noise, inv_lam_n, finite, dissipating,
                          heat_rate, g0, dg0, prm)
                _surface_temperatures(W, c, surface, prm)
        n_above, n_masked = _accumulate_step(W, c, j, surface[ROW_T_PS], dt, mask, T_low, T_ps, T_ps_max, T_ps_int,
                                             rate_int, bed_time, surface[ROW_RATE], prm)
        if carried:
            _material_sources(j, surface[ROW_T_PS], surface[ROW_RATE], dt, mask, T_ig, material)
        # the residence pass changes nothing in a cell where no lane is above the lowest threshold and no
        # lane has a run above one going (residence[j] == 0): skipped there.  residence[j] is cleared only
        # when every lane has just reset its runs.
        if n_above > 0 or residence[j] != 0:
            accumulate_residence(j, surface[ROW_T_PS], dt, mask, T_ig, time_above, run_above, longest_above)
            residence[j] = 1 if (n_above > 0 or n_masked > 0) else 0


@njit(**INLINE)
def _core_temperatures(W, c, surface, E_hs_max, mask, hot, prm):
    """T_c of every lane of cell c, on the solid Hugoniot at the solid's own pressure (physics.md 5.3), into
    the rows ROW_T_C and ROW_T_PS (T_ps = T_c without hot-spot heat), and E_hs_max of the bed material.
    Returns the number of lanes with hot-spot heat (E_hs > 0)."""
    T_c = surface[ROW_T_C]
    Tps = surface[ROW_T_PS]
    n_hot = 0
    for r in range(W[W_A].shape[1]):
        # the solid's own pressure p_s = P + alpha_g dp (P under F0, where dp = 0)
        p_s = W[W_P][c, r] + (1.0 - W[W_A][c, r]) * W[W_DP][c, r]
        tc = hugoniot_temperature(p_s, prm.p_ref, prm.rho_s_ref, prm.g1, prm.pi1, prm.cv1)
        T_c[r] = tc
        Tps[r] = tc
        e_hs = W[W_EHS][c, r]
        if hot:
            bed = W[W_INF][c, r] < BED_FRACTION
            E_hs_max[r] = e_hs if (mask[r] and bed and e_hs > E_hs_max[r]) else E_hs_max[r]
            n_hot += 1 if e_hs > 0.0 else 0
    return n_hot


@njit(**INLINE)
def _collapse(W, c, j, div, surface, beta_cache, max_speed, noise, inv_lam_n, finite, dissipating, heat_rate, g0,
              dg0, prm):
    """Pore radii R, R_e and V3 (physics.md 5.2), beta_s (left in ``beta_cache``), the collapse speed
    Rdot = max(0, -DR/Dt) from the face-velocity divergence ``div`` and A_h = beta_s Rdot/(lambda_s n) of
    T_ps = T_c + A_h L (5.6), in every lane of cell c, into the rows of ``surface``.  Where ``dissipating``
    the surface flux is heat_rate/(4 pi R^2 N_g) instead (docs/energy.md): A_h = heat_rate/(4 pi R^2 N_g
    lambda_s n)."""
    R = surface[ROW_PORE_RADIUS]
    Re = surface[ROW_SHELL_RADIUS]
    V3 = surface[ROW_V3]
    collapse_speed = surface[ROW_COLLAPSE_SPEED]
    A_h = surface[ROW_A_H]
    for r in range(W[W_A].shape[1]):
        a = W[W_A][c, r]
        ag = 1.0 - a
        rs = W[W_RS][c, r]
        n_pores = (a * rs + ag * W[W_RG][c, r]) * W[W_NG][c, r]
        # one logarithm of alpha_g serves the pore radius and the configuration pressure
        log_ag = log(ag)
        R[r], Re[r], V3[r] = pore_geometry_log(ag, log_ag, n_pores)
        s, ls = clipped_log_one_minus(a, log_ag)
        beta = configuration_pressure_log(a, rs, s, ls, prm.A_B, prm.m_B, prm.n_B, prm.a0_B, g0, dg0)
        beta_cache[j, r] = beta
        # Rdot = -R (d_x u/3)(1 - K/alpha_g), positive exactly under compaction (physics.md 5.2); under
        # F2 ``div`` holds D ln R^3/Dt of the finite-rate law itself (scheme._update_cell_finite)
        d = div[j, r]
        fac = 1.0 if finite else radius_rate_factor(a, W[W_P][c, r], prm.g1, prm.pi1, prm.g2, prm.pi2)
        dR_dt = -R[r] * d * THIRD * fac
        # the same compaction test as the E_hs source (scheme._update_cell): round-off jumps are not
        # compaction (hotspot.ROUNDOFF_COMPRESSION), so the flux condition and the energy constraint
        # of physics.md 5.5 see one source
        dR_dt = dR_dt if d < -noise * max_speed[r] else 0.0
        collapse_speed[r] = dR_dt
        if dissipating:
            hr = heat_rate[j, r]
            A_h[r] = hr * inv_lam_n / (FOUR_PI * R[r] * R[r] * n_pores) if hr > 0.0 else 0.0
        else:
            A_h[r] = beta * dR_dt * inv_lam_n if dR_dt > 0.0 else 0.0


@njit(**INLINE)
def _surface_temperatures(W, c, surface, prm):
    """T_ps of every lane of cell c with hot-spot heat (physics.md 5.6) into the row ROW_T_PS, from the
    rows of _core_temperatures and _collapse: the filled shell where the flux-balance root lies outside
    it, else the bracket-safe Newton of ``hotspot.pore_surface_temperature``, run here lane by lane with
    the same arithmetic (a lane stops iterating when its own step is below tolerance; the loop ends when
    no lane iterates)."""
    T_c = surface[ROW_T_C]
    Tps = surface[ROW_T_PS]
    R = surface[ROW_PORE_RADIUS]
    Re = surface[ROW_SHELL_RADIUS]
    V3 = surface[ROW_V3]
    A_h = surface[ROW_A_H]
    L = surface[ROW_LAYER]
    c3 = surface[ROW_NEWTON_C]
    act = surface[ROW_ITERATING]
    use_newton = surface[ROW_USE_NEWTON]
    inv_cv1 = 1.0 / prm.cv1
    n_prof = prm.n_prof
    nl = W[W_A].shape[1]
    n_newton = 0
    for r in range(nl):
        e_hs = W[W_EHS][c, r]
        L0, cc, newton, dT_filled = surface_setup(e_hs * inv_cv1, A_h[r], R[r], Re[r], V3[r], n_prof)
        L[r] = L0
        c3[r] = cc
        newton = newton and e_hs > 0.0
        act[r] = 1.0 if newton else 0.0
        use_newton[r] = act[r]
        n_newton += 1 if newton else 0
        # filled shell: the layer spans the whole shell (physics.md 5.6)
        Tps[r] = T_c[r] + dT_filled if (e_hs > 0.0 and not newton) else Tps[r]
    if n_newton > 0:
        for _ in range(NEWTON_MAX_ITER):
            n_active = 0
            for r in range(nl):
                Ln, step = newton_step(L[r], c3[r], W[W_EHS][c, r] * inv_cv1, R[r], n_prof)
                on = act[r] > 0.0
                L[r] = Ln if on else L[r]
                on = on and not (step < NEWTON_RTOL * R[r])
                act[r] = 1.0 if on else 0.0
                n_active += 1 if on else 0
            if n_active == 0:
                break
        for r in range(nl):
            Tps[r] = T_c[r] + A_h[r] * L[r] if use_newton[r] > 0.0 else Tps[r]


@njit(**INLINE)
def _accumulate_step(W, c, j, Tps, dt, mask, T_low, T_ps, T_ps_max, T_ps_int, rate_int, bed_time, rate_row, prm):
    """T_ps of cell c (j) from the row ``Tps`` into the state's T_ps, and the bed-material accumulators
    T_ps_max, T_ps_int += dt T_ps, rate_int += dt Rdot_rxn (physics.md 6.1, 6.4) of the stepping lanes.

    On return ``Tps`` holds T_ps of bed material and 0 for injected material (below every threshold, for
    accumulate_residence), and ``rate_row`` the rate of the stepping lanes' bed material (0 elsewhere).  Returns (lanes above the lowest threshold T_low, NaN included; lanes not
    stepping)."""
    n_above = 0
    n_masked = 0
    for r in range(W[W_A].shape[1]):
        m = mask[r]
        t = Tps[r]
        a = W[W_A][c, r]
        bed = W[W_INF][c, r] < BED_FRACTION
        mb = m and bed
        T_ps[j, r] = t if m else T_ps[j, r]
        T_ps_max[j, r] = t if (mb and t > T_ps_max[j, r]) else T_ps_max[j, r]
        rate = reaction_rate(a, W[W_RS][c, r], W[W_RG][c, r], t, prm)
        h = dt[r]
        T_ps_int[j, r] = T_ps_int[j, r] + h * t if mb else T_ps_int[j, r]
        rate_int[j, r] = rate_int[j, r] + h * rate if mb else rate_int[j, r]
        bed_time[j, r] = bed_time[j, r] + h if mb else bed_time[j, r]
        rate_row[r] = rate if mb else 0.0
        # injected material is below every threshold: it never adds time above, and ends a run above
        t = t if bed else 0.0
        Tps[r] = t
        n_above += 0 if t <= T_low else 1  # NaN counts as above: its cell is never skipped
        n_masked += 0 if m else 1
    return n_above, n_masked


@njit(**INLINE)
def _shell_pass(W, c, j, dt, t, mask, surface, beta_cache, heat_rate, dissipating, theta, record, sgrid, sprm,
                sscratch, slane, srows, prm):
    """One step of the pore shells of cell c (interior index j) in every lane (shell.shell_step), from the rows
    of _core_temperatures and _collapse, and T_ps = T_c + theta_0 into the row ROW_T_PS.

    The step's heat per unit solid mass is the surface flux of the closure over the pore surface, times dt:
    surface_flux_heating(beta_s Rdot) dt on the configuration route, heat_rate dt/(alpha_s rho_s) on the
    dissipation route (the reservoir's own increment, docs/energy.md); 0 where the pores do not collapse, where
    E_hs = 0 and in lanes not stepping.  The audit rows of ``record`` take alpha_s rho_s dx times the heat and the step's
    reaction heat; the first step whose start state has run away sets the runaway time (the start ``t`` of the
    step), cell and first bed cell."""
    nl = W[W_A].shape[1]
    R = surface[ROW_PORE_RADIUS]
    V3 = surface[ROW_V3]
    Rdot = surface[ROW_COLLAPSE_SPEED]
    T_c = surface[ROW_T_C]
    Tps = surface[ROW_T_PS]
    heat = srows[SHELL_HEAT]
    rho3 = srows[SHELL_RHO3]
    v23 = srows[SHELL_V23]
    reacted = srows[SHELL_REACTED]
    runaway = srows[SHELL_RUNAWAY]
    dx = prm.dx
    for r in range(nl):
        rho3[r], v23[r] = shell_coordinates(R[r], V3[r])
        ars = W[W_A][c, r] * W[W_RS][c, r]
        if dissipating:
            hr = heat_rate[j, r]
            h = hr * dt[r] / ars if hr > 0.0 else 0.0
        else:
            h = surface_flux_heating(beta_cache[j, r] * Rdot[r], R[r], V3[r], W[W_RS][c, r]) * dt[r]
            h = h if Rdot[r] > 0.0 else 0.0
        # (only where the reservoir holds heat, as for the closure: a lane's heat does not depend on whether
        # another lane made the cell active)
        heat[r] = h if (mask[r] and W[W_EHS][c, r] > 0.0) else 0.0
        reacted[r] = 0.0
    shell_step(theta, j, heat, T_c, rho3, v23, dt, srows[SHELL_Y], mask, sgrid, sprm, sscratch, slane, reacted,
               runaway)
    for r in range(nl):
        m = mask[r]
        ars_dx = W[W_A][c, r] * W[W_RS][c, r] * dx
        record[REC_HEAT_INPUT, r] = record[REC_HEAT_INPUT, r] + ars_dx * heat[r] if m else record[REC_HEAT_INPUT, r]
        record[REC_REACTION_HEAT, r] = (record[REC_REACTION_HEAT, r] + ars_dx * reacted[r] if m
                                        else record[REC_REACTION_HEAT, r])
        Tps[r] = T_c[r] + theta[0, j, r]
    for r in range(nl):
        if mask[r] and runaway[r] > 0.0 and math.isnan(record[REC_RUNAWAY_TIME, r]):
            record[REC_RUNAWAY_TIME, r] = t[r]
            record[REC_RUNAWAY_CELL, r] = j
            record[REC_BED_START, r] = first_bed_cell(W, r)


@njit(**INLINE)
def first_bed_cell(W, r):
    """The first interior cell of lane r that holds bed material (inflow_fraction < BED_FRACTION), -1 if none: the
    rule of pipeline.products.front.first_bed_cell on one lane of the state, inside the kernel (at a runaway,
    which need not fall on a frame)."""
    nx = W[W_INF].shape[0] - 2 * NG
    for j in range(nx):
        if W[W_INF][j + NG, r] < BED_FRACTION:
            return j
    return -1


@njit(**INLINE)
def _material_sources(j, Tps, rate_row, dt, mask, T_ig, material):
    """The step's increments of the material-frame accumulators of cell j (physics.md 6.8), after the transport
    that carried them with the solid: dt where T_ps > T_ig (rows 0..n_T_ig-1), the running peak of T_ps (row
    n_T_ig) and dt Rdot (row n_T_ig + 1), in bed material of the stepping lanes (``Tps`` and ``rate_row`` are
    0 elsewhere, as _accumulate_step leaves them)."""
    nt = T_ig.shape[0]
    nl = Tps.shape[0]
    for k in range(nt):
        thr = T_ig[k]
        row = material[k]
        for r in range(nl):
            row[j, r] = row[j, r] + dt[r] if (mask[r] and Tps[r] > thr) else row[j, r]
    peak = material[nt]
    rint = material[nt + 1]
    for r in range(nl):
        m = mask[r]
        v = Tps[r]
        peak[j, r] = v if (m and v > peak[j, r]) else peak[j, r]
        rint[j, r] = rint[j, r] + dt[r] * rate_row[r] if m else rint[j, r]
