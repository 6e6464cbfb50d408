"""Solver unit tests: relaxation, EOS, discrete conservation, bounds, import purity (physics.md 9.8-9.10)."""
import ast
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.run.parameters import solver_params
from pipeline.run.simulate import chunk_dataset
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
    """solver/ imports numpy, numba and math (plus typing for the Params declaration) and its own modules;
    numba_setup.py, which picks the cache folder from the environment and the bytes of solver/, also the
    standard library's hashlib, os, sys and pathlib."""
    allowed = {"numpy", "numba", "math", "typing"}
    for f in (ROOT / "solver").glob("*.py"):
        ok = allowed | ({"hashlib", "os", "sys", "pathlib"} if f.name == "numba_setup.py" else set())
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [] if node.level > 0 else [node.module.split(".")[0]]
            else:
                continue
            assert set(names) <= ok, (f.name, names)


def test_numba_setup_is_the_solvers_and_explicit(tmp_path):
    """Importing pipeline leaves Numba alone; importing solver sets the cache folder to
    $XDG_CACHE_HOME/hotspots/numba-<hash of solver/> (also when numba was imported first), and an explicit
    NUMBA_CACHE_DIR wins."""
    import os
    import subprocess
    import sys

    code = ("import os, numba.core.config as c; import pipeline, pipeline.config, pipeline.workflow; "
            "print(os.environ.get('NUMBA_CACHE_DIR')); import solver.state; "
            "from solver.numba_setup import numba_cache_dir; print(os.environ['NUMBA_CACHE_DIR'], c.CACHE_DIR, numba_cache_dir())")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT, check=True)
    before, after = out.stdout.splitlines()
    assert before == "None"
    env_dir, numba_dir, default = after.split()
    assert env_dir == numba_dir == default
    assert Path(env_dir).parent == tmp_path / "hotspots" and len(Path(env_dir).name) == len("numba-") + 16
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.splitlines()[1].split()[:2] == [str(tmp_path / "mine")] * 2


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


def _relaxation_reference(a1, p1, p2, ars, arg, mom, ene, g1, pi1, g2, pi2):
    """The instantaneous relaxation of physics.md 4.3 step by step: the final pressure from sum_k alpha_k(p) = 1
    by bisection-safe root finding (not the quadratic), the fractions from relaxation.relaxed_fraction, then
    the mixture pressure from the conserved energy (relaxation.mixture_pressure) and the reinitialised phase
    energies."""
    from scipy.optimize import brentq

    def excess(p):
        return relaxed_fraction(a1, p1, p, g1, pi1) + relaxed_fraction(1 - a1, p2, p, g2, pi2) - 1.0

    lo = -min(pi1, pi2) + 1e-9 * max(pi1, pi2, 1.0)
    pr = brentq(excess, lo, 1e13, xtol=1e-12, rtol=4 * np.finfo(float).eps, maxiter=500)
    a1n = relaxed_fraction(a1, p1, pr, g1, pi1)
    rho = ars + arg
    rho_e = ene - 0.5 * mom * mom / rho
    pm = mixture_pressure(a1n, rho_e, g1, pi1, g2, pi2)
    return pr, a1n, pm


def test_fused_relaxation_of_the_time_loop_matches_the_textbook_steps():
    """scheme.relax_cell_from with the pressure of scheme.relax_pressure (what every cell update of the time
    loop runs, scheme._rk_cell then _update_cell) against the textbook steps of physics.md 4.3
    (_relaxation_reference), on random states whose total energy is off the phase energies by a few percent,
    as after a step (the non-conservative phase-energy updates do not sum to the conservative one).
    Checked: the relaxed fraction, the mixture pressure of the reinitialisation, phase energies that sum to the
    conserved internal energy, densities, 1/rho, 1/(alpha_s rho_s) and c_f.  A reset that keeps the relaxed
    pressure, a mixture pressure formed with the old alpha_s, or a swapped K_1/K_2 fails."""
    from solver.scheme import relax_cell_from, relax_pressure

    rng = np.random.default_rng(21)
    for g1, pi1, g2, pi2 in ((5.5, 3.1139e9, 1.4, 0.0), (4.4, 6e8, 1.4, 0.0), (1.62, 141e9, 2.43, 5.3e9)):
        for _ in range(300):
            a1 = rng.uniform(0.05, 0.95)
            p1, p2 = 10 ** rng.uniform(5, 9, size=2)
            rs, rg, u = 1000 * rng.uniform(0.5, 3), rng.uniform(0.5, 50), rng.uniform(-500, 500)
            ars, arg = a1 * rs, (1 - a1) * rg
            rho = ars + arg
            ares = a1 * (p1 + g1 * pi1) / (g1 - 1)
            areg = (1 - a1) * (p2 + g2 * pi2) / (g2 - 1)
            mom = rho * u
            ene = (ares + areg) * (1 + rng.uniform(-0.03, 0.03) * max(p1, p2) / (ares + areg)) + 0.5 * rho * u * u
            pr_ref, a1n_ref, pm_ref = _relaxation_reference(a1, p1, p2, ars, arg, mom, ene, g1, pi1, g2, pi2)
            if not (pm_ref + pi1 > 0 and pm_ref + pi2 > 0):
                continue
            pr = relax_pressure(a1, ares, areg, g1, pi1, g2, pi2)
            scale = max(abs(pr_ref), pi1, pi2)
            assert abs(pr - pr_ref) <= 1e-12 * scale
            code, a1n, p, ares_n, areg_n, un, rsn, rgn, inv_rho, inv_ars, cf, skip = relax_cell_from(
                a1, ars, arg, mom, ene, ares, areg, pr, g1, pi1, g2, pi2)
            assert code == S.OK and not skip
            assert a1n == pytest.approx(a1n_ref, rel=1e-11)
            assert abs(p - pm_ref) <= 1e-11 * max(abs(pm_ref), pi1, pi2)
            assert ares_n == pytest.approx(a1n * (p + g1 * pi1) / (g1 - 1), rel=1e-12)
            assert areg_n == pytest.approx((1 - a1n) * (p + g2 * pi2) / (g2 - 1), rel=1e-12)
            # the reinitialisation conserves total energy
            assert ares_n + areg_n + 0.5 * mom * un == pytest.approx(ene, rel=1e-13)
            assert un == pytest.approx(u, rel=1e-14) and inv_rho == pytest.approx(1 / rho, rel=1e-14)
            assert rsn == pytest.approx(ars / a1n, rel=1e-12) and rgn == pytest.approx(arg / (1 - a1n), rel=1e-12)
            assert inv_ars == pytest.approx(1 / ars, rel=1e-12)
            c2 = (a1n * g1 * (p + pi1) + (1 - a1n) * g2 * (p + pi2)) / rho  # sum_k Y_k c_k^2 (physics.md 1.1)
            assert cf == pytest.approx(np.sqrt(c2), rel=1e-12)


def test_fused_relaxation_skip_and_failure_codes():
    """The documented exception of physics.md 4.3: where the reinitialised mixture pressure is inadmissible
    but the relaxed one is not, the cell keeps the relaxed pressure and its phase energies and reports a
    skip.  An inadmissible input is reported with the first failing check of the documented order (non-finite,
    then alpha_s or partial densities, then the relaxed pressure).  A skip that is not reported, or that keeps
    the inadmissible reinitialised pressure, fails; so does a wrong precedence of the codes."""
    from solver.scheme import relax_cell_from, relax_pressure

    g1, pi1, g2, pi2 = HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"]
    a1, p1, p2, rs, rg = 0.8, 1e5, 1e5, 1903.0, 1.1606
    ars, arg = a1 * rs, (1 - a1) * rg
    ares, areg = a1 * (p1 + g1 * pi1) / (g1 - 1), (1 - a1) * (p2 + g2 * pi2) / (g2 - 1)
    pr = relax_pressure(a1, ares, areg, g1, pi1, g2, pi2)
    assert pr == pytest.approx(1e5, rel=1e-6)
    # total energy well below what the relaxed phases hold: the mixture closure gives p < 0 = -p_inf of air
    ene = 0.5 * a1 * g1 * pi1 / (g1 - 1)
    code, a1n, p, ares_n, areg_n, *_, skip = relax_cell_from(a1, ars, arg, 0.0, ene, ares, areg, pr, g1, pi1, g2,
                                                             pi2)
    assert code == S.OK and skip
    assert p == pr and ares_n == pytest.approx(a1n * (pr + g1 * pi1) / (g1 - 1), rel=1e-14)
    assert areg_n == pytest.approx((1 - a1n) * pr / (g2 - 1), rel=1e-14)
    e0 = ares + areg
    cases = [((a1, ars, arg, 0.0, np.nan, ares, areg, pr), S.FAIL_NAN),
             ((1.2, ars, arg, 0.0, e0, ares, areg, pr), S.FAIL_ALPHA),
             ((1.2, ars, arg, 0.0, np.inf, ares, areg, pr), S.FAIL_NAN),
             ((a1, -ars, arg, 0.0, e0, ares, areg, pr), S.FAIL_ALPHA),
             ((a1, ars, arg, 0.0, e0, ares, areg, -2 * pi1), S.FAIL_PRESSURE),
             ((a1, ars, arg, 0.0, e0, ares, areg, np.nan), S.FAIL_PRESSURE),
             ((1.2, ars, arg, 0.0, e0, ares, areg, -2 * pi1), S.FAIL_ALPHA)]
    for args, expected in cases:
        assert relax_cell_from(*args, g1, pi1, g2, pi2)[0] == expected, (args, expected)


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("hugoniot", [False, True])
@pytest.mark.parametrize("fixed, s_fixed", [(False, 0.0), (True, 0.0), (True, 60.0)])
def test_lane_wise_hllc_is_the_scalar_flux_bit_for_bit(order, hugoniot, fixed, s_fixed):
    """The face sweep of the time loop (scheme._face_states, which reconstructs and computes the outer
    waves, then scheme._face_fluxes, three lane loops with the upwind side selected by value and by bit
    blend) gives exactly the bits of riemann.hllc_flux on the same face states, lane by lane: subsonic,
    supersonic both ways, strong compressions (where the Hugoniot star state falls back to the isentrope),
    walls and pistons.  Picking the wrong side's n_g or E_hs, a swapped row of the fan scratch, or a
    lane loop that reads another lane's wave speeds fails."""
    from solver.riemann import hllc_flux
    from solver.scheme import F_USTAR, _face_fluxes, _face_states, face_buffers, primitive_buffers

    rng = np.random.default_rng(31 + order + 2 * hugoniot)
    g1, pi1, g2, pi2 = HMX["g1"], HMX["pi1"], HMX["g2"], HMX["pi2"]
    nl = 24
    ncell = 6
    W = primitive_buffers(ncell, nl)
    W[S.W_A][:] = rng.uniform(0.55, 0.99, (ncell, nl))
    W[S.W_RS][:] = 1903.0 * rng.uniform(1.0, 1.05, (ncell, nl))
    W[S.W_RG][:] = 1.16 * rng.uniform(1.0, 8.0, (ncell, nl))
    W[S.W_U][:] = rng.choice([-1, 1], (ncell, nl)) * 10 ** rng.uniform(-1, 3.7, (ncell, nl))
    W[S.W_P][:] = 10 ** rng.uniform(5, 9, (ncell, nl))
    W[S.W_NG][:] = 1e11 * rng.uniform(0.5, 2, (ncell, nl))
    W[S.W_EHS][:] = rng.uniform(0, 500, (ncell, nl))
    # the inflow tracer rides on the upwind mass flux like n_g: with the tracer equal to n_g its flux must be
    # F_NGP bit for bit (the tracer of the wrong side, or another mass flux, fails); dp = p_s - p_g = 0, the
    # equilibrium states riemann.hllc_flux takes
    W[S.W_INF][:] = W[S.W_NG]
    W[S.W_DP][:] = 0.0
    W[S.W_U][:, :4] = [[4000.0], [4000.0], [-4000.0], [-4000.0], [4000.0], [4000.0]]  # supersonic faces
    W[S.W_U][:3, 4:8], W[S.W_U][3:, 4:8] = 3000.0, -3000.0  # head-on: strong compression at face 3
    F, Sl, WL, WR, HW = face_buffers(ncell, nl)
    c = 3  # the face between cells 2 and 3 (with cells 1 and 4 for the MUSCL slopes)
    _face_states(W, c - 1, WL, WR, Sl, 1, HW, g1, pi1, g2, pi2, order, 0, False)  # slopes of the left cell
    _face_states(W, c, WL, WR, Sl, 0, HW, g1, pi1, g2, pi2, order, 0, False)
    _face_fluxes(WL, WR, F, HW, 0, g1, pi1, g2, pi2, hugoniot, fixed, s_fixed, False)
    if order == 1:
        for k in range(S.NPRIM):
            assert np.array_equal(WL[k], W[k][c - 1]) and np.array_equal(WR[k], W[k][c])
    rows = (S.A_S, S.ARS, S.ARG, S.MOM, S.ENE, S.ARES, S.AREG, S.NGP, S.EHS, F_USTAR)
    assert np.array_equal(F[S.INF][0], F[S.NGP][0])
    hllc_prims = (S.W_A, S.W_RS, S.W_RG, S.W_U, S.W_P, S.W_NG, S.W_EHS)  # the primitives hllc_flux takes
    for r in range(nl):
        left = [WL[k][r] for k in hllc_prims]
        right = [WR[k][r] for k in hllc_prims]
        ref = hllc_flux(*left, *right, g1, pi1, g2, pi2, hugoniot, fixed, s_fixed)
        got = [F[q][0, r] for q in rows]
        assert np.array_equal(np.array(got), np.array(ref), equal_nan=True), (r, np.array(got) - np.array(ref))
