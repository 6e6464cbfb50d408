"""The bed at rest ahead of the wave is not stepped (physics.md 4.7, solver/integrate.rest_front).

Every run here is compared with the same run with every cell stepped (``rest_tol`` = 0), the code path the
tolerance switches off; the comparisons are bounded by the rest tolerance, not by numbers of this code."""
import numpy as np
import pytest

from pipeline.perf.bench import paper_params, paper_state, paper_thresholds
from solver import state as S
from solver.integrate import integrate

FIELDS = [S.F_U, S.F_P, S.F_T_PS, S.F_ALPHA_S, S.F_RATE]
TOL = 1.0e-10  # the shipped model.rest_tolerance


def _run(prm, U0, t_end, columns=None, **kw):
    U = U0[:, :, columns].copy() if columns is not None else U0.copy()
    out = integrate(U, np.linspace(0.0, t_end, 6), prm, FIELDS, paper_thresholds(), **kw)
    assert (out["status"] == 0).all()
    return out


def _rel(a, b, floor):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor)))


@pytest.mark.parametrize("flow", [S.FLOW_INSTANT, S.FLOW_FINITE_RATE])
def test_skipping_the_bed_at_rest_moves_no_output_beyond_the_tolerance(flow):
    """The paper problem at 10 us (the wave half-way through 120 cells), 8 random beds: with the bed at rest
    unstepped the solver updates a fraction of the cell-steps, and every output agrees with the run that steps
    every cell to far below what any product prints, and as closely as that run agrees with itself started
    from an initial state one ulp away: the change is round-off."""
    cells = 120
    prm0 = paper_params(cells, 2, 1, flow)._replace(rest_tol=0.0)
    prm = prm0._replace(rest_tol=TOL)
    U0 = paper_state(prm0, cells, 8, seed=3)
    full, rest = _run(prm0, U0, 10e-6), _run(prm, U0, 10e-6)
    # what round-off alone does: one ulp more total energy in every cell of the initial state
    U1 = U0.copy()
    U1[S.ENE] = np.nextafter(U1[S.ENE], np.inf)
    ulp = _run(prm0, U1, 10e-6)
    assert np.array_equal(full["cell_updates"], full["steps"] * cells)
    fraction = rest["cell_updates"] / (rest["steps"] * cells)
    assert (fraction < 0.75).all() and (fraction > 0.1).all()
    assert np.abs(rest["steps"] - full["steps"]).max() <= 1
    v = abs(prm.v_left)
    # velocities within a few times the tolerance's velocity, everywhere and at every frame
    assert np.nanmax(np.abs(rest["frames"][0] - full["frames"][0])) < 100 * TOL * v
    # pressures and pore-surface temperatures to 1e-8 relative (what the tolerance's velocity carries:
    # dp ~ rho c du, 1e3 kg/m3 x 3e3 m/s x 6e-9 m/s ~ 2e-2 Pa on 1e5 Pa)
    assert _rel(rest["frames"][1], full["frames"][1], 1e5) < 1e-8
    assert _rel(rest["frames"][2], full["frames"][2], 300.0) < 1e-8
    for k in ("T_ps_max", "T_ps_int", "bed_time"):
        assert _rel(rest[k], full[k], 1e-300) < 1e-8, k
    assert _rel(rest["rate_int"], full["rate_int"], 1e-300) < 1e-6
    # and no larger than what one ulp of the initial state moves (within a factor 20): a round-off change
    for k, floor in (("T_ps_max", 300.0), ("T_ps_int", 1e-300), ("rate_int", 1e-300)):
        assert _rel(rest[k], full[k], floor) <= 20 * _rel(ulp[k], full[k], floor) + 1e-14, k
    for q, floor in enumerate((1e-3, 1e5, 300.0, 0.1)):  # u, p, T_ps, alpha_s (FIELDS)
        assert _rel(rest["frames"][q], full["frames"][q], floor) <= 20 * _rel(ulp["frames"][q], full["frames"][q],
                                                                             floor) + 1e-14, FIELDS[q]
    # residence times: equal to within one step where a threshold is crossed at all
    dt = prm.cfl * prm.dx / 3000.0
    assert np.abs(rest["time_above"] - full["time_above"]).max() <= dt
    # the cells left at rest take no flux from their stepped neighbours, and the totals of mass, momentum and
    # energy still change by the boundary fluxes alone, to round-off
    for out in (rest, full):
        for k in (S.ARS, S.ARG, S.MOM, S.ENE):
            q = S.TRACKED.index(k)
            d = out["totals1"][q] - out["totals0"][q]
            b = out["boundary_flux"][q, 0] - out["boundary_flux"][q, 1]
            scale = np.abs(out["totals0"][q]) + np.abs(out["boundary_flux"][q]).sum(axis=0)
            assert np.all(np.abs(d - b) <= 1e-12 * scale), k


def test_a_disturbance_inside_the_bed_is_stepped():
    """A pressure pulse at rest in the middle of the bed (not a wave from the piston): after the first step,
    which updates every cell, its cells are disturbed and stay in the stepped range, so the run agrees with
    the run that steps every cell.  A solver that froze the bed ahead of the piston's wave by position
    alone would leave the pulse where it was."""
    cells = 120
    prm0 = paper_params(cells, 2, 1, S.FLOW_INSTANT)._replace(rest_tol=0.0)
    prm = prm0._replace(rest_tol=TOL)
    U0 = paper_state(prm0, cells, 4, seed=5)
    mid = S.NG + 90
    U0[S.ENE, mid - 2:mid + 2] *= 1.5  # about 1.5 x the bed's pressure in four cells at rest
    full, rest = _run(prm0, U0, 4e-6), _run(prm, U0, 4e-6)
    u_full = full["frames"][0, -1]
    assert np.abs(u_full[95:110]).max() > 1e-2  # the pulse has moved the bed around it
    assert np.nanmax(np.abs(rest["frames"][0] - full["frames"][0])) < 100 * TOL * abs(prm.v_left)
    assert _rel(rest["frames"][1], full["frames"][1], 1e5) < 1e-8


def test_a_lane_bits_do_not_depend_on_the_stepped_range_of_its_block():
    """Lanes of one block step different ranges (one bed with a pulse ahead of the wave, stepped everywhere;
    the others only behind their fronts): every output of each bed is the same bits alone and in the block."""
    cells = 96
    prm = paper_params(cells, 2, 1, S.FLOW_FINITE_RATE)._replace(rest_tol=TOL)
    U0 = paper_state(prm, cells, 4, seed=7)
    U0[S.ENE, S.NG + 80:S.NG + 83, 0] *= 1.5
    together = _run(prm, U0, 3e-6)
    assert together["cell_updates"][0] > together["cell_updates"][1:].max() + 10 * together["steps"][0]
    for r in range(4):
        alone = _run(prm, U0, 3e-6, columns=[r])
        for k, v in alone.items():
            if k != "U":
                assert np.array_equal(v[..., 0], together[k][..., r], equal_nan=v.dtype.kind == "f"), (r, k)
