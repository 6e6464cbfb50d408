"""Solver unit tests: relaxation, EOS, discrete conservation, bounds, import purity (physics.md 9.8-9.10)."""
import ast
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.simulate import chunk_dataset, solver_params
from solver import eos
from solver import state as S
from solver.initial import conserved_state
from solver.integrate import TRACKED, integrate
from solver.relaxation import mixture_pressure, relaxed_fraction, relaxed_pressure

ROOT = Path(__file__).resolve().parents[1]
HMX = dict(g1=5.5, pi1=3.1139e9, g2=1.4, pi2=0.0)


def test_relaxation_volume_fractions_sum_to_one():
    """The closed-form root makes alpha_s(p) + alpha_g(p) = 1 to 1e-14 on random admissible states."""
    rng = np.random.default_rng(1)
    for _ in range(2000):
        a1 = rng.uniform(1e-6, 1 - 1e-6)
        p1 = 10 ** rng.uniform(3, 9.5) - (HMX["pi1"] * rng.uniform(0, 0.5))
        p2 = 10 ** rng.uniform(3, 9)
        p = relaxed_pressure(a1, p1, 1 - a1, p2, HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"])
        s1 = relaxed_fraction(a1, p1, p, HMX["g1"], HMX["pi1"])
        s2 = relaxed_fraction(1 - a1, p2, p, HMX["g2"], HMX["pi2"])
        assert p > -HMX["pi2"]
        assert abs(s1 + s2 - 1.0) < 1e-14


def test_relaxation_conserves_internal_energy():
    """Each phase on e - e0 + p (v - v0) = 0 and sum alpha = 1 keep sum alpha_k rho_k e_k unchanged."""
    rng = np.random.default_rng(2)
    g1, pi1, g2, pi2 = HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"]
    for _ in range(200):
        a1 = rng.uniform(0.05, 0.95)
        p1, p2 = 10 ** rng.uniform(5, 9, size=2)
        p = relaxed_pressure(a1, p1, 1 - a1, p2, g1, pi1, g2, pi2)
        s1 = relaxed_fraction(a1, p1, p, g1, pi1)
        before = a1 * eos.volumetric_energy(p1, g1, pi1) + (1 - a1) * eos.volumetric_energy(p2, g2, pi2)
        after = s1 * eos.volumetric_energy(p, g1, pi1) + (1 - s1) * eos.volumetric_energy(p, g2, pi2)
        assert after == pytest.approx(before, rel=1e-12)
        # and the mixture closure recovers the same pressure from that energy
        assert mixture_pressure(s1, after, g1, pi1, g2, pi2) == pytest.approx(p, rel=1e-9)


def test_eos_round_trips_and_reference_temperature():
    rng = np.random.default_rng(3)
    for g, pi in ((5.5, 3.1139e9), (1.4, 0.0), (4.4, 6e8)):
        for _ in range(50):
            rho, p = rng.uniform(0.5, 3000), rng.uniform(1e3, 1e9)
            e = eos.volumetric_energy(p, g, pi) / rho
            assert eos.pressure(rho, e, g, pi) == pytest.approx(p, rel=1e-9, abs=1e-6 * pi)
    # PHYS cv_s is defined so that T(p0, rho_s0) = 300 K exactly (physics.md 2)
    assert eos.temperature(1903.0, 1e5, 5.5, 3.1139e9, 1212.1) == pytest.approx(300.0, abs=0.02)
    # Hugoniot through its own origin, and against the independent T_c values of physics.md 5.3
    assert eos.hugoniot_volume_ratio(1e5, 1e5, 5.5, 3.1139e9) == 1.0
    for p, T in ((1e5, 300.000), (32.8e6, 302.58), (0.1e9, 307.85), (1e9, 376.88)):
        assert eos.hugoniot_temperature(p, 1e5, 1903.0, 5.5, 3.1139e9, 1212.1) == pytest.approx(T, abs=0.02)


def _box(order, flow="kapila"):
    """Closed box: two walls, random alpha_s, Gaussian pressure pulse (physics.md 9.8).  Under F2 the rate
    is the default one, whose relaxation time (~10 ns) is of the order of the time step: the relaxation is
    neither frozen nor instantaneous."""
    cfg = load_config(ROOT / "configs" / "verification" / "hmx_air_compaction.yaml",
                      ["boundary.left.type=wall", "boundary.left.velocity=0.0", f"model.order={order}",
                       f"model.cfl={0.5 if order == 2 else 0.8}", "grid.cells=100", f"model.flow={flow}"])
    prm = solver_params(cfg)
    rng = np.random.default_rng(4)
    nx, nr = cfg.grid.cells, 3
    x = (np.arange(nx) + 0.5) * cfg.dx
    a = rng.uniform(0.6, 0.9, size=(nx, nr))
    p = 1e5 + 5e7 * np.exp(-((x - 0.006) / 0.001) ** 2)[:, None]
    U = conserved_state(a, 1903.0, 1.1606 * (p / 1e5) ** (1 / 1.4), 0.0, p, 1e14, prm)
    return integrate(U, np.linspace(0, 10e-6, 3), prm, [S.F_P], [600.0]), cfg


@pytest.mark.parametrize("order, flow", [(1, "kapila"), (2, "kapila"), (1, "finite_rate"), (2, "finite_rate")])
def test_closed_box_conserves_mass_and_energy_to_round_off(order, flow):
    out, _ = _box(order, flow)
    assert (out["status"] == 0).all()
    tot0, tot1, bf = out["totals0"], out["totals1"], out["boundary_flux"]
    for k in (S.ARS, S.ARG, S.ENE):
        q = TRACKED.index(k)
        np.testing.assert_array_equal(bf[q], 0.0)  # walls: no mass or energy crosses
        assert np.all(np.abs(tot1[q] - tot0[q]) <= 1e-12 * np.abs(tot0[q])), k
    q = TRACKED.index(S.MOM)
    dmom = tot1[q] - tot0[q]
    wall_impulse = bf[q, 0] - bf[q, 1]  # int (P_left - P_right) dt
    assert np.all(np.abs(wall_impulse) > 0)
    assert np.all(np.abs(dmom - wall_impulse) <= 1e-12 * (np.abs(bf[q, 0]) + np.abs(bf[q, 1])))


def test_piston_energy_balance():
    """The piston's work through x = 0 is the whole change of total energy, to round-off."""
    from flowcases import run

    ds = run("hmx_air_compaction")
    assert abs(float(ds.energy_error)) < 1e-12
    assert abs(float(ds.mass_error_solid)) < 1e-12 and abs(float(ds.mass_error_gas)) < 1e-12


def test_bounds_stress_random_beds():
    """20 realizations, alpha_s ~ N(0.8, 0.05^2) truncated to [0.55, 0.99] per cell, piston 60 m/s, 34 us."""
    cfg = load_config(ROOT / "configs" / "paper.yaml",
                      ["porosity.sigma=[0.05]", "monte_carlo.realizations=20", "monte_carlo.chunk_size=20",
                       "grid.cells=200", "time.output_interval=1.0e-6", "output.fields=[alpha_s, p, T_ps]"])
    ds = chunk_dataset(cfg, 0, 0)
    assert (ds.status == 0).all(), ds.status.values
    a = ds.alpha_s.values
    assert np.isfinite(a).all() and a.min() > 0 and a.max() < 1
    assert (ds.p.values > 0).all()
    assert ds.T_ps.min() > 0


def test_failure_is_detected_and_localised():
    """A state forced out of the admissible set stops that realization only, with cell and time recorded."""
    cfg = load_config(ROOT / "configs" / "verification" / "hmx_air_compaction.yaml", ["grid.cells=50"])
    prm = solver_params(cfg)
    nx = cfg.grid.cells
    U = conserved_state(np.full((nx, 3), 0.8), 1903.0, 1.1606, 0.0, 1e5, 1e14, prm)
    U[S.A_S, S.NG + 17, 1] = 1.5  # realization 1, cell 17: alpha_s outside (0, 1)
    out = integrate(U, np.linspace(0, 2e-6, 3), prm, [S.F_ALPHA_S], [600.0])
    assert list(out["status"]) == [S.OK, S.FAIL_ALPHA, S.OK]
    assert out["fail_cell"][1] == 17 and out["fail_time"][1] == 0.0
    assert np.isnan(out["frames"][0, :, :, 1]).all()  # nothing recorded, nothing clipped
    np.testing.assert_array_equal(out["frames"][0, :, :, 0], out["frames"][0, :, :, 2])


def test_solver_imports_only_numerics():
    """solver/ imports numpy, numba and math (plus typing for the Params declaration) and its own modules."""
    allowed = {"numpy", "numba", "math", "typing"}
    for f in (ROOT / "solver").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [] if node.level > 0 else [node.module.split(".")[0]]
            else:
                continue
            assert set(names) <= allowed, (f.name, names)


def test_cfl_step_uses_the_frozen_sound_speed():
    """A bed at rest: every step is cfl dx / c_f with c_f^2 = Y_s c_s^2 + Y_g c_g^2 (physics.md 1.1, 4.4),
    2999.8 m/s for HMX-air at alpha_s = 0.8 and 1 bar; 10.5 steps' worth of time takes exactly 11 steps."""
    from reference.jump import Phase, frozen_speed
    from solver.riemann import frozen_sound_speed

    cfg = load_config(ROOT / "configs" / "verification" / "hmx_air_compaction.yaml",
                      ["boundary.left.type=wall", "boundary.left.velocity=0.0", "grid.cells=20"])
    prm = solver_params(cfg)
    c_f = frozen_sound_speed(0.8, 1903.0, 1.1606, 1e5, prm.g1, prm.pi1, prm.g2, prm.pi2)
    ref = frozen_speed([Phase(5.5, 3.1139e9, 1903.0, 0.8), Phase(1.4, 0.0, 1.1606, 0.2)], 1e5)
    assert c_f == pytest.approx(ref, rel=1e-12) and c_f == pytest.approx(2999.8, abs=0.05)
    U = conserved_state(np.full((20, 1), 0.8), 1903.0, 1.1606, 0.0, 1e5, 1e14, prm)
    dt = prm.cfl * prm.dx / c_f
    for n, t_end in ((11, 10.5 * dt), (10, 10.0 * dt * (1 - 1e-12))):
        out = integrate(U.copy(), np.array([0.0, t_end]), prm, [S.F_P], [600.0])
        assert out["steps"][0] == n


def _physical_flux(a, rs, rg, u, p, ng, eh, g1, pi1, g2, pi2):
    """The flux of the six-equation relaxation system of one relaxed state, written out (physics.md 4.2):
    (u a, a rs u, (1-a) rg u, rho u^2 + p, (rho E + p) u, a rs e_s u, (1-a) rg e_g u, rho n_g u, a rs E_hs u)."""
    ars, arg = a * rs, (1 - a) * rg
    rho = ars + arg
    ares = a * (p + g1 * pi1) / (g1 - 1)
    areg = (1 - a) * (p + g2 * pi2) / (g2 - 1)
    rE = ares + areg + 0.5 * rho * u * u
    return np.array([a * u, ars * u, arg * u, rho * u * u + p, (rE + p) * u, ares * u, areg * u,
                     rho * ng * u, ars * eh * u, u])


@pytest.mark.parametrize("u", [-400.0, -30.0, 0.0, 45.0, 3500.0])
@pytest.mark.parametrize("hugoniot", [False, True])
def test_hllc_flux_is_consistent(u, hugoniot):
    """HLLC is consistent: with the same relaxed state on both sides it returns that state's physical flux
    (Toro 10.4; here through the wave fan, the star states and the upwind selection of riemann.hllc_flux,
    which the time loop runs split into lane loops).  The supersonic state (3500 m/s > c_f ~ 3000 m/s) takes
    the upwind flux itself, the others go through a star region."""
    from solver.riemann import hllc_flux

    state = (0.8, 1903.0, 1.1606 * 3, u, 2.0e7, 7.0e10, 40.0)
    got = np.array(hllc_flux(*state, *state, HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"], hugoniot,
                             False, 0.0))
    ref = _physical_flux(*state, **HMX)
    # per component, relative to its own size (to a velocity-independent scale where it vanishes, u = 0)
    scale = np.abs(_physical_flux(*state[:3], 3000.0, *state[4:], **HMX))
    assert np.all(np.abs(got - ref) <= 1e-12 * np.maximum(np.abs(ref), 1e-12 * scale)), got - ref


def test_hllc_flux_at_a_wall_carries_no_mass():
    """At a wall face (fixed contact speed 0, mirror ghost state) the mass, energy and scalar fluxes vanish
    exactly and the momentum flux is the star pressure, above the wall-side pressure of a gas pushed into
    the wall (physics.md 4.5)."""
    from solver.riemann import hllc_flux

    left = (0.8, 1903.0, 3.5, 60.0, 2.0e7, 7.0e10, 40.0)
    mirror = (0.8, 1903.0, 3.5, -60.0, 2.0e7, 7.0e10, 40.0)
    f = hllc_flux(*left, *mirror, HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"], False, True, 0.0)
    fa, f_ars, f_arg, f_mom, f_ene, f_ares, f_areg, f_ng, f_eh, u_face = f
    assert fa == 0.0 and f_ars == 0.0 and f_arg == 0.0 and f_ene == 0.0 and f_ng == 0.0 and f_eh == 0.0
    assert u_face == 0.0 and f_mom > 2.0e7
