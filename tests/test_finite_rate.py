"""F2, finite-rate compaction (physics.md 1.3, docs/finite_rate.md): the relaxation step against an
independent equilibrium, and the limits of the model (tau -> 0: F0; tau -> infinity: alpha_s frozen,
frozen sound speed; tau << pulse time: Wood speed; translation of a porosity step heats nothing)."""
import math

import numpy as np
import pytest
from flowcases import config, crossing, front_speed, run

from pipeline.studies.convergence import observed_order, richardson, run_metrics
from pipeline.run.simulate import deterministic_dataset
from solver.finite_rate import relax_finite
from solver.scheme import relax_pressure

G1, PI1, G2, PI2 = 5.5, 3.1139e9, 1.4, 0.0
C_F = 2999.8  # frozen sound speed of HMX/air at alpha_s = 0.8, 1 bar (physics.md 1.1)
C_W = 21.44  # Wood speed, same state
F0_FRONT = 341.8  # F0's relaxation-route front speed at 200/400 cells (physics.md 9.5, independent run)


def _equilibrium(a0, ares0, areg0):
    """(alpha_eq, p_eq) by bisection: each phase on e_k - e_k0 + p (v_k - v_k0) = 0 at the common final
    pressure p, i.e. a_k (p + g_k pi_k)/(g_k - 1) = (alpha rho e)_k0 - p (a_k - a_k0), and sum a_k = 1
    (written out here, independently of the closed-form quadratic of the solver)."""
    def fractions(p):
        a_s = (ares0 + p * a0) / ((p + G1 * PI1) / (G1 - 1) + p)
        a_g = (areg0 + p * (1 - a0)) / ((p + G2 * PI2) / (G2 - 1) + p)
        return a_s, a_g

    lo, hi = 1.0, 1e10
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        a_s, a_g = fractions(mid)
        lo, hi = (mid, hi) if a_s + a_g > 1 else (lo, mid)
    return fractions(lo)[0], lo


def _state(p_s, p_g, a=0.8, rho_s=1903.0, rho_g=1.1606):
    ares = a * (p_s + G1 * PI1) / (G1 - 1)
    areg = (1 - a) * (p_g + G2 * PI2) / (G2 - 1)
    return dict(a=a, ars=a * rho_s, arg=(1 - a) * rho_g, mom=0.0, ene=ares + areg, ares=ares, areg=areg)


def _relax(s, dt, second, inv_tau):
    pr = relax_pressure(s["a"], s["ares"], s["areg"], G1, PI1, G2, PI2)
    out = relax_finite(s["a"], s["ars"], s["arg"], s["mom"], s["ene"], s["ares"], s["areg"], 1.392e14, pr, dt,
                       second, 0.3, inv_tau, G1, PI1, G2, PI2)
    code, a, P, dp, ares, areg = out[:6]
    assert code == 0
    return dict(s, a=a, ares=ares, areg=areg), P, dp


@pytest.mark.parametrize("dt_over_tau", [0.01, 0.7, 5.0, 1e4])
def test_one_rk2_step_of_pure_relaxation_decays_exactly(dt_over_tau):
    """A step of SSP-RK2 without fluxes (stage 1, Heun average, stage 2 with its factor) moves alpha_s from
    alpha_s0 to alpha_eq + (alpha_s0 - alpha_eq) exp(-dt/tau), the exact decay, for any dt/tau; the phase
    energies keep summing to the total energy.  Relaxing the Heun average with exp(-dt/tau) instead
    (over-relaxation by ~1.5x) or a wrong equilibrium fails this."""
    s0 = _state(3.0e7, 1.0e5)
    a_eq, p_eq = _equilibrium(s0["a"], s0["ares"], s0["areg"])
    tau = 1e-8
    dt = dt_over_tau * tau
    s1, _, _ = _relax(s0, dt, False, 1 / tau)
    half = {k: 0.5 * (s0[k] + s1[k]) for k in s0}
    s2, P, dp = _relax(half, dt, True, 1 / tau)
    expected = a_eq + (s0["a"] - a_eq) * math.exp(-dt_over_tau)
    assert abs(s2["a"] - expected) <= 1e-9 * abs(s0["a"] - a_eq) + 1e-15
    assert s2["ares"] + s2["areg"] == pytest.approx(s0["ene"], rel=1e-14)
    if dt_over_tau > 100:  # relaxed: one pressure, the independent equilibrium one
        assert abs(dp) < 1e-6 * p_eq
        assert P == pytest.approx(p_eq, rel=1e-8)


def test_frozen_relaxation_changes_nothing_and_positivity_holds_when_stiff():
    """tau -> infinity leaves alpha_s exactly unchanged; tau << dt on a violent disequilibrium (solid at
    1 GPa, gas at 1 bar) still gives an admissible, relaxed state."""
    s0 = _state(3.0e7, 1.0e5)
    s1, _, dp = _relax(s0, 1e-8, False, 1e-30)
    assert s1["a"] == s0["a"]
    assert dp == pytest.approx(3.0e7 - 1.0e5, rel=1e-9)
    s0 = _state(1.0e9, 1.0e5)
    s1, P, dp = _relax(s0, 1e-6, False, 1e12)
    a_eq, p_eq = _equilibrium(s0["a"], s0["ares"], s0["areg"])
    assert 0 < s1["a"] < 1 and P > 0
    assert s1["a"] == pytest.approx(a_eq, rel=1e-12) and P == pytest.approx(p_eq, rel=1e-8)


def _front(ds, t_min):
    a = ds.alpha_s.values
    a1 = float(np.median(a[10:40, -1]))
    return front_speed(ds, "alpha_s", 0.5 * (0.8 + a1), t_min), a1, float(np.median(ds.p.values[10:40, -1]))


def test_tau_to_zero_recovers_the_f0_front_and_plateau():
    """F2 relaxes where F0 does (after each stage's update), so tau -> 0 is F0: the compaction front at
    341.8 m/s (the independent F0 value) and F0's plateau, within 0.5 %."""
    f0 = run("hmx_air_compaction")
    f2 = run("hmx_air_compaction", model__flow="finite_rate", model__compaction__tau="1.0e-15")
    s0, a0, p0 = _front(f0, 17e-6)
    s2, a2, p2 = _front(f2, 17e-6)
    assert s2 == pytest.approx(F0_FRONT, rel=0.005)
    assert s2 == pytest.approx(s0, rel=0.005)
    assert a2 == pytest.approx(a0, rel=0.005) and p2 == pytest.approx(p0, rel=0.005)


def test_resolved_front_is_slower_than_f0_and_near_the_isentropic_jump():
    """At the default rate a front forms and is steady over the last half of the run; its speed lies
    between the snowplow bound v_p/alpha_g0 = 300 m/s and F0's 341.8 m/s, near the nearly isentropic
    jump of 304.5 m/s (physics.md 1.3), and alpha_s rises to ~0.99 behind it."""
    ds = run("hmx_air_compaction", model__flow="finite_rate", grid__cells=400,
             output__fields="[alpha_s, p, T_ps, T_c, E_hs]")
    m = run_metrics(ds, 0.8, 60.0)
    assert m["front_speed_first"] == pytest.approx(m["front_speed_last"], rel=0.01)
    assert 300.0 < m["front_speed"] < 0.95 * F0_FRONT
    assert m["front_speed"] == pytest.approx(304.5, rel=0.02)
    assert 0.98 < m["alpha_s1"] < 1.0


def test_tau_to_infinity_freezes_alpha_s_and_sound_travels_at_the_frozen_speed():
    """tau = 1e30 s (infinite): alpha_s is only advected (a uniform bed stays at 0.8 to round-off) and a small
    piston pulse travels at the frozen speed c_f = 2999.8 m/s (physics.md 1.1), not at the Wood speed."""
    ds = run("acoustic_limit", model__flow="finite_rate", model__compaction__tau="1.0e30", grid__length="0.016",
             grid__cells="400", time__t_end="4.0e-6", time__output_interval="0.25e-6",
             analysis__probe__t="2.0e-6")
    assert np.max(np.abs(ds.alpha_s.values - 0.8)) < 1e-12
    sigma = front_speed(ds, "u", 0.005, 2e-6)
    assert sigma == pytest.approx(C_F, rel=0.01)


def test_fast_relaxation_sound_travels_at_the_wood_speed():
    """tau = 1e-10 s, far below the pulse time (and below the time step, ~7 ns): a small piston pulse
    travels at the Wood speed c_W = 21.44 m/s (physics.md 1.1, 9.6)."""
    cfg = config("acoustic_limit", grid__cells=100)
    ds = run("acoustic_limit", grid__cells=100, model__flow="finite_rate", model__compaction__tau="1.0e-10")
    sigma = front_speed(ds, "u", 0.5 * cfg.boundary.left.velocity, cfg.time.t_end / 2)
    assert sigma == pytest.approx(C_W, rel=0.01)


def test_translating_porosity_step_heats_nothing():
    """A porosity step (alpha_s 0.7 | 0.85) carried at 100 m/s at uniform pressure, at the default rate:
    nothing compacts, so no pore-wall heat (E_hs = 0 and T_ps = T_c exactly), p and u stay uniform, and
    the step arrives where the flow carries it.  A compaction rate taken from the partial derivative of
    alpha_s (its advective change) would heat the passing step."""
    base = config("hmx_air_compaction")
    step = {"type": "riemann", "x0": 0.004,
            "left": {"alpha_s": 0.7, "rho_s": 1903.0, "rho_g": 1.1606, "u": 100.0, "p": 1.0e5},
            "right": {"alpha_s": 0.85, "rho_s": 1903.0, "rho_g": 1.1606, "u": 100.0, "p": 1.0e5}}
    from pipeline.config import config_from_dict

    d = base.to_dict()
    d.update(initial=step, boundary={"left": {"type": "transmissive"}, "right": {"type": "transmissive"}})
    d["model"]["flow"] = "finite_rate"
    d["grid"]["cells"] = 100
    d["time"] = {"t_end": 20.0e-6, "output_interval": 2.0e-6}
    d["analysis"]["probe"]["t"] = 10.0e-6
    d["output"]["fields"] = ["alpha_s", "u", "p", "T_ps", "T_c", "E_hs"]
    cfg = config_from_dict(d)
    ds = deterministic_dataset(cfg)
    assert float(np.abs(ds.E_hs).max()) == 0.0
    assert float(np.abs(ds.T_ps - ds.T_c).max()) == 0.0
    assert np.max(np.abs(ds.p.values / 1e5 - 1)) < 1e-6
    assert np.max(np.abs(ds.u.values / 100 - 1)) < 1e-9
    centre = crossing(ds.x.values, ds.alpha_s.isel(t=-1).values, 0.775)
    assert abs(centre - (0.004 + 100.0 * 20e-6)) <= 2 * cfg.dx


def test_convergence_metrics_on_a_synthetic_front():
    """run_metrics against closed forms: a tanh front x_f = x0 + s t of half-width w has speed s and a
    10-90 % width 2 atanh(0.8) w; the peak excess is taken only over bed material after t_min (a larger
    excess in injected material and one before t_min are ignored)."""
    import xarray as xr

    s, w, x0, v_p = 300.0, 2e-4, 4e-3, 60.0
    x = (np.arange(4000) + 0.5) * 4e-6
    t = np.linspace(0.0, 20e-6, 41)
    X, T = np.meshgrid(x, t, indexing="ij")
    a = 0.8 + 0.15 * 0.5 * (1 - np.tanh((X - x0 - s * T) / w))
    Tc = np.full_like(X, 301.0)
    bump = 50.0 * np.exp(-((X - 0.010) / 3e-4) ** 2) * (T == t[30])
    injected = 400.0 * (X < v_p * T + 0.5e-3)
    early = 300.0 * np.exp(-((X - 0.012) / 3e-4) ** 2) * (T == t[4])
    dims = ("x", "t")
    ds = xr.Dataset({"alpha_s": (dims, a), "p": (dims, np.full_like(X, 1e6)), "T_c": (dims, Tc),
                     "T_ps": (dims, Tc + bump + injected + early), "E_hs": (dims, np.full_like(X, 5.0))},
                    coords={"x": x, "t": t})
    m = run_metrics(ds, 0.8, v_p)
    assert m["front_speed"] == pytest.approx(s, rel=1e-4)
    assert m["front_width"] == pytest.approx(2 * math.atanh(0.8) * w, rel=2e-3)
    assert m["alpha_s1"] == pytest.approx(0.95, abs=1e-6)
    assert m["excess"] == pytest.approx(50.0, rel=1e-3) and m["excess_t"] == t[30]


def test_observed_order_and_richardson_on_an_exact_sequence():
    f = [10.0 - 3.0 * h ** 1.5 for h in (1.0, 0.5, 0.25, 0.125)]
    p = observed_order(f)
    assert np.isnan(p[:2]).all() and p[2:] == pytest.approx(1.5, rel=1e-12)
    assert richardson(f, p[-1]) == pytest.approx(10.0, rel=1e-12)
    assert np.isnan(observed_order([1.0, 2.0, 1.5])[2])  # differences of both signs: no order


def test_face_gas_pressure_stays_within_the_cells_gas_pressures():
    """MUSCL face states of a non-equilibrium state: the gas pressure p_g = P - alpha_s dp at a face lies
    within its cells' p_g.  Here p_g = 1 bar in every cell while dp ~ 7e7 Pa and alpha_s vary, as behind a
    piston start-up in a white-noise bed; limiting P, alpha_s and dp each on its own would put
    p_g = -4.2 MPa at the face (computed by hand)."""
    from solver.scheme import NFAN, _face_states_all
    from solver.state import NPRIM, W_A, W_DP, W_P, W_RG, W_RS, W_U

    a = np.array([0.761, 0.87, 0.856])
    dp = np.array([79.0e6, 69.0e6, 47.0e6])
    p_g = 1.0e5
    W = np.zeros((NPRIM, 3, 1))
    W[W_A, :, 0] = a
    W[W_DP, :, 0] = dp
    W[W_P, :, 0] = p_g + a * dp
    W[W_RS, :, 0] = 1903.0
    W[W_RG, :, 0] = 1.1606
    W[W_U, :, 0] = 0.0
    WL = np.zeros((NPRIM, 1))
    WR = np.zeros((NPRIM, 1))
    S = np.zeros((NPRIM, 2, 1))
    HW = np.zeros((NFAN, 1))
    _face_states_all.py_func(W, 1, WL, WR, S, 0, HW, G1, PI1, G2, PI2, True, False, True)
    for side in (WL, WR):
        pg_face = side[W_P][0] - side[W_A][0] * side[W_DP][0]
        assert abs(pg_face - p_g) < 1.0  # round-off of P ~ 6e7 only


def test_piston_start_up_on_a_white_noise_bed_stays_admissible():
    """Realization 2 of sigma = 0.05 (configs/converged.yaml, 800 cells) failed with an inadmissible
    relaxed pressure at t = 0.11 us, 5 cells from the piston: the gas energy of the cell went negative
    (white noise per 800-cell cell, the field the preset had then)."""
    from pipeline.config import load_config
    from pipeline.run.simulate import sample_fields
    from pathlib import Path

    cfg = load_config(Path(__file__).resolve().parents[1] / "configs" / "converged.yaml",
                      ["time.t_end=2.5e-7", "time.output_interval=1.25e-7", "analysis.probe.t=1.25e-7",
                       "porosity.field.grain_size=null"])
    fields, _ = sample_fields(cfg, 4, [2])
    ds = deterministic_dataset(cfg, alpha_s=fields[:, 0])
    assert int(ds.status.values) == 0
