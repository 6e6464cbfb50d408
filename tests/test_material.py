"""What the solid carries through the time loop: the pore shells of the thermal-memory model and the
material-frame accumulators (solver/material.py, solver/hotspot_pass.py; docs/hotspot_shell.md 8, physics.md 6.8).

Each check is an invariant or a closed form of the production time loop (solver.integrate.integrate):
- a uniform state translating through a transmissive inflow face: a piece of solid that entered at x = 0 has
  spent exactly x/u in the domain, the Eulerian cell the whole run;
- the shells' heat audit closes to round-off, and on the dissipation route the shells receive exactly the heat
  the reservoir receives from the flow;
- what the solid carries does not feed back into the flow (the flow's bits do not change), and a realization's
  shell and material outputs do not depend on the batch it runs in;
- a piston fast enough drives the shells into thermal runaway (Frank-Kamenetskii criterion), a slow one does not.
"""
import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.run.parameters import FIELD_CODE, initial_state, output_times, solver_params
from pipeline.run.simulate import sample_fields
from solver.integrate import integrate
from solver.state import EHS, HOTSPOT_SHELL, TRACKED

CONSISTENT = "configs/consistent.yaml"
Q_HMX = 5.68e6  # J/kg, docs/hotspot_shell.md 2.3


def _solve(cfg, alpha_s=None, fields=("T_ps", "alpha_s", "p", "u"), **params):
    prm = solver_params(cfg)._replace(**params)
    U = initial_state(cfg, prm, alpha_s)
    return integrate(U, output_times(cfg), prm, [FIELD_CODE[f] for f in fields], np.asarray(cfg.analysis.T_ig, float))


def _translating(cells, u=100.0, t_end=40e-6):
    """A uniform bed at rest pressure moving at u through transmissive faces; T_ig below its core temperature."""
    return load_config(CONSISTENT, [f"grid.cells={cells}", "grid.length=0.008", f"time.t_end={t_end}",
                                    f"time.output_interval={t_end}", "analysis.probe.t=1e-6", f"initial.u={u}",
                                    "boundary.left.type=transmissive", "boundary.right.type=transmissive",
                                    "hotspot.source=configuration", "analysis.T_ig=[250.0]",
                                    "output.energy_audit=false"])


def test_translating_state_material_time_is_the_time_since_entry():
    """u = 100 m/s for 40 us: the material that entered through x = 0 at time t - x/u has been above 250 K
    (T_c = 300 K everywhere) for x/u; the Eulerian time above is t_end in every cell.  The transport is second
    order (a linear profile is transported exactly) except in the inflow cell, which has no slope: there the
    error is dx/(2u); further in, the carried time is exact to within one time step (the step's source is
    added after its transport).  A donor cell would be off by dx/(2u) everywhere."""
    u, t_end = 100.0, 40e-6
    for cells in (100, 200):
        cfg = _translating(cells, u, t_end)
        out = _solve(cfg, material=1)
        assert out["status"][0] == 0
        dt = t_end / out["steps"][0]
        x = (np.arange(cells) + 0.5) * cfg.dx
        eul = out["time_above"][0, :, 0]
        mat = out["material_time_above"][0, :, 0]
        np.testing.assert_allclose(eul, t_end, rtol=1e-12)
        settled = x < 0.5 * u * t_end
        err = np.abs(mat - x / u)
        assert err[settled].max() <= 0.5 * cfg.dx / u * (1 + 1e-6)
        inner = settled & (np.arange(cells) >= 10)
        assert err[inner].max() <= dt < 0.05 * cfg.dx / u
        # material that was in the domain from the start (x > u t, beyond the kink's numerical width) has the whole run
        far = x > u * t_end + 30 * cfg.dx
        assert far.sum() >= 10
        np.testing.assert_allclose(mat[far], t_end, rtol=1e-6)
        assert mat.min() > 0 and mat.max() <= t_end * (1 + 1e-12)


@pytest.fixture(scope="module")
def consistent_shell():
    """The consistent preset (dissipation route, F2) on 100 cells for 8 us, four random beds, shell and material on."""
    cfg = load_config(CONSISTENT, ["grid.cells=100", "time.t_end=8e-6", "analysis.probe.t=6e-6",
                                   "monte_carlo.realizations=4", "monte_carlo.chunk_size=4"])
    alpha, _ = sample_fields(cfg, 4, range(4))
    return cfg, alpha, _solve(cfg, alpha, shell=HOTSPOT_SHELL, heat=Q_HMX, material=1)


def test_shell_audit_closes_and_is_paid_by_the_reservoir(consistent_shell):
    """content = heat input + reaction heat - outflow to round-off (donor-cell transport conserves, the backward
    Euler step conserves, inflow carries cold shells); on the dissipation route the heat input is the reservoir's
    source: the change of the domain's alpha_s rho_s E_hs plus what its boundary fluxes carried out."""
    cfg, _, out = consistent_shell
    inp, rxn = out["shell_heat_input"], out["reaction_heat"]
    assert np.all(inp > 0)
    residual = out["shell_heat_content"] - inp - rxn + out["shell_heat_outflow"]
    np.testing.assert_array_less(np.abs(residual), 1e-12 * inp)
    q = TRACKED.index(EHS)
    source = out["totals1"][q] - out["totals0"][q] - (out["boundary_flux"][q, 0] - out["boundary_flux"][q, 1])
    np.testing.assert_allclose(inp, source, rtol=1e-11)


def test_carried_quantities_do_not_change_the_flow(consistent_shell):
    """One-way coupling: alpha_s, p and u frames and the final state are the same bits with the shells and the
    material accumulators off; T_ps is the shell's own (it differs)."""
    cfg, alpha, on = consistent_shell
    off = _solve(cfg, alpha)
    for q in (1, 2, 3):  # alpha_s, p, u
        np.testing.assert_array_equal(on["frames"][q], off["frames"][q])
    np.testing.assert_array_equal(on["U"], off["U"])
    assert not np.array_equal(on["frames"][0], off["frames"][0])
    assert np.all(np.isnan(off["runaway_time"])) and np.all(off["shell_heat_input"] == 0)
    assert np.all(off["material_time_above"] == 0)


def test_shell_outputs_do_not_depend_on_the_batch(consistent_shell):
    """Realization 2 alone gives the bits it has in the batch of four (cells are stepped by the lanes that need
    it; a lane's shell must not depend on its neighbours' activity)."""
    cfg, alpha, batch = consistent_shell
    alone = _solve(cfg, alpha[:, 2:3], shell=HOTSPOT_SHELL, heat=Q_HMX, material=1)
    for k in ("frames", "material_time_above", "material_T_ps_max", "material_rate_int", "time_above", "T_ps_max",
              "shell_heat_input", "shell_heat_content", "reaction_heat"):
        np.testing.assert_array_equal(alone[k][..., 0], batch[k][..., 2], err_msg=k)


@pytest.mark.parametrize("velocity, runs_away", [(60.0, False), (200.0, True)])
def test_runaway_in_the_time_loop(velocity, runs_away):
    """The consistent preset's uniform bed: at 60 m/s the hot spots stay far below ignition (peak T_ps about
    360 K); at 200 m/s the shells run away, and after the flagged step the reaction takes the runaway cell's
    surface towards the adiabatic excess Q/cv = 4686 K (thermal explosion), which no subcritical shell reaches."""
    cfg = load_config(CONSISTENT, ["grid.cells=100", "time.t_end=8e-6", "time.output_interval=0.1e-6",
                                   "analysis.probe.t=6e-6", f"boundary.left.velocity={velocity}"])
    out = _solve(cfg, shell=HOTSPOT_SHELL, heat=Q_HMX)
    assert out["status"][0] == 0
    t_run = out["runaway_time"][0]
    T = out["frames"][0][:, :, 0]  # (t, x)
    if not runs_away:
        assert np.isnan(t_run) and out["runaway_cell"][0] == -1
        assert np.nanmax(T) < 600.0
        return
    assert 0 < t_run < cfg.time.t_end
    j = out["runaway_cell"][0]
    assert 0 <= out["runaway_bed_start"][0] <= j
    times = output_times(cfg)
    before = times <= t_run
    assert np.nanmax(T[before, j]) < 1500.0  # flagged before the explosion, not after it
    assert np.nanmax(T[:, j]) > 2500.0
    assert out["reaction_heat"][0] > 0.0
