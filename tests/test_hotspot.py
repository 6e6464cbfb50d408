"""Pore-surface temperature model, configuration energy and rate (physics.md 3, 5, 6.1, 9.10)."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from flowcases import crossing, front_speed, run
from solver.configuration import configuration_energy, configuration_pressure
from solver.eos import hugoniot_temperature
from solver.hotspot import arrhenius_rate, pore_surface_temperature, shell_phi

HMX = dict(p0=1e5, rho0=1903.0, gamma=5.5, p_inf=3.1139e9, cv=1212.1)


def T_core(p):
    """Independent closed form of the solid Hugoniot temperature (physics.md 2, 5.3), numpy."""
    g, pi, p0 = HMX["gamma"], HMX["p_inf"], HMX["p0"]
    v = ((g + 1) * (p0 + pi) + (g - 1) * (p + pi)) / ((g + 1) * (p + pi) + (g - 1) * (p0 + pi)) / HMX["rho0"]
    return (p + pi) * v / ((g - 1) * HMX["cv"])


def test_configuration_energy_reference_values():
    """B and beta_s at A = 2000 J/kg, a0 = 0.5, rho_s = 1903 (physics.md 3)."""
    B = lambda a: configuration_energy(a, 2000.0, 1.01, 1.4, 0.5)
    beta = lambda a: configuration_pressure(a, 1903.0, 2000.0, 1.01, 1.4, 0.5)
    assert B(0.8) == pytest.approx(70.67, abs=0.01)
    assert B(0.959) == pytest.approx(333.9, abs=0.1)
    assert beta(0.8) == pytest.approx(1.178e6, rel=1e-3)
    assert beta(0.9) == pytest.approx(3.075e6, rel=1e-3)
    assert beta(0.959) == pytest.approx(5.913e6, rel=1e-3)
    assert B(0.5) == 0.0 and B(0.3) == 0.0 and beta(0.4) == 0.0  # no configuration energy below a0
    # beta_s = a rho_s dB/da, checked against a central difference of B
    h = 1e-6
    assert beta(0.85) == pytest.approx(0.85 * 1903.0 * (B(0.85 + h) - B(0.85 - h)) / (2 * h), rel=1e-6)


@pytest.mark.parametrize("L, expected", [(1e-7, 0.096843), (1e-6, 1.032366), (5e-6, 6.793012), (8e-6, 13.186813)])
def test_shell_average_closed_form(L, expected):
    """Phi(L) against quadrature and the T_bar - T_c values of physics.md 9.10 (R 4 um, R_e 12 um, n 5, 200 K)."""
    R, Re, n, dTs = 4e-6, 12e-6, 5.0, 200.0
    integral, _ = quad(lambda r: ((R + L - r) / L) ** n * r * r, R, R + L, epsabs=0, epsrel=1e-13)
    assert L * shell_phi(L, R, n) == pytest.approx(integral, rel=1e-11)
    assert dTs * 3 * L * shell_phi(L, R, n) / (Re ** 3 - R ** 3) == pytest.approx(expected, abs=2e-6)


def test_core_temperature_values():
    for p, T in ((1e5, 300.000), (32.8e6, 302.58), (0.1e9, 307.85), (1e9, 376.88)):
        assert hugoniot_temperature(p, 1e5, 1903.0, 5.5, 3.1139e9, 1212.1) == pytest.approx(T, abs=0.01)
        assert hugoniot_temperature(p, 1e5, 1903.0, 5.5, 3.1139e9, 1212.1) == pytest.approx(T_core(p), rel=1e-13)


def test_surface_temperature_limits_and_monotonicity():
    R, Re, n, Tc, A_h = 5e-6, 12e-6, 5.0, 310.0, 2e8
    assert pore_surface_temperature(Tc, 0.0, A_h, R, Re, n) == (Tc, 0.0)  # no heat: T_ps = T_c
    last = Tc
    for dT in np.geomspace(1e-4, 50, 60):
        T, L = pore_surface_temperature(Tc, dT, A_h, R, Re, n)
        assert T > last  # monotone in E_hs
        assert 0 < L <= Re - R  # L* <= L_max
        # the two closures agree: T_ps - T_c = A_h L* (flux balance) unless the shell is full
        if L < Re - R:
            assert T - Tc == pytest.approx(A_h * L, rel=1e-9)
        # and the shell average equals the deposited heat
        assert (T - Tc) * 3 * L * shell_phi(L, R, n) / (Re ** 3 - R ** 3) == pytest.approx(dT, rel=1e-8)
        last = T


def test_surface_temperature_n1_by_hand():
    """n = 1, R = 1, R_e = 2, A_h = 1: Phi(1/2) = 1/2 + 1/6 + 1/48 = 33/48, so dT = 3 (1/4)(33/48)/7 gives L* = 1/2."""
    T, L = pore_surface_temperature(300.0, 33.0 / 448.0, 1.0, 1.0, 2.0, 1.0)
    assert L == pytest.approx(0.5, rel=1e-9)
    assert T == pytest.approx(300.5, rel=1e-12)
    # filled shell (no surface flux): the whole excess sits in a profile spanning the shell
    T, L = pore_surface_temperature(300.0, 0.1, 0.0, 1.0, 2.0, 1.0)
    phi = 0.5 + 1.0 / 3.0 + 1.0 / 12.0
    assert L == 1.0 and T == pytest.approx(300.0 + 0.1 * 7.0 / (3.0 * phi), rel=1e-12)


@pytest.mark.parametrize("T, expected", [(300, 2.17e-19), (600, 3.293), (650, 98.43), (700, 1810.6), (750, 22589)])
def test_arrhenius_closed_form(T, expected):
    assert arrhenius_rate(float(T), 1.0, 5e19, 2.65e4) == pytest.approx(expected, rel=5e-4)
    assert arrhenius_rate(float(T), 1.52e-4, 5e19, 2.65e4) == pytest.approx(1.52e-4 * 5e19 * math.exp(-2.65e4 / T))


def test_pure_translation_heats_nothing():
    """A porosity step carried at 50 m/s through transmissive boundaries: T_ps = T_c and E_hs = 0 throughout."""
    ds = run("hmx_air_compaction", boundary__left__type="transmissive", boundary__right__type="transmissive",
             initial="{type: riemann, x0: 0.004, left: {alpha_s: 0.7, rho_s: 1903.0, rho_g: 1.1606, u: 50.0, "
                     "p: 1.0e5}, right: {alpha_s: 0.8, rho_s: 1903.0, rho_g: 1.1606, u: 50.0, p: 1.0e5}}",
             time__t_end=100e-6, time__output_interval=10e-6, configuration_energy__A=3.0e4)
    a = ds.alpha_s.values
    assert a.min() < 0.71 and a.max() > 0.79  # the step is still there, carried ~5 mm
    assert crossing(ds.x.values, a[:, -1], 0.75) == pytest.approx(0.004 + 50 * 100e-6, abs=3 * 8e-5)
    # Only round-off heats: the mixture closure amplifies it by p_inf/p ~ 3e4 (physics.md 11), so p and u
    # carry ~1e-8 relative noise after 3000 steps, which the rectified source max(0, -DR/Dt) turns into
    # E_hs ~ 1e-6 J/kg (1e-9 of the 1250 J/kg a 50 m/s shock would deliver).  A partial-derivative or |dR/dt|
    # source (the original code's) would heat the advected step by orders of magnitude more.
    assert float(np.abs(ds.p / 1e5 - 1).max()) < 1e-7
    assert float(np.abs(ds.E_hs).max()) < 1e-5
    np.testing.assert_allclose(ds.T_ps.values, T_core(ds.p.values), rtol=0, atol=1e-6)


@pytest.fixture(scope="module")
def compaction():
    return run("hmx_air_compaction", configuration_energy__A=3.0e4, time__output_interval=0.5e-6)


def test_compaction_wave_hot_spot_rides_the_front(compaction):
    ds = compaction
    x, t = ds.x.values, ds.t.values
    T = ds.T_ps.values
    sel = np.where(t >= t[-1] / 2)[0]
    peaks = []
    for k in sel:
        i = int(np.argmax(T[:, k]))
        # parabolic refinement of the peak position
        y0, y1, y2 = T[i - 1, k], T[i, k], T[i + 1, k]
        peaks.append(x[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) * (x[1] - x[0]))
    v_peak = np.polyfit(t[sel], peaks, 1)[0]
    v_front = front_speed(ds, "alpha_s", 0.5 * (0.8 + np.median(ds.alpha_s.values[20:60, -1])), t[-1] / 2)
    assert v_peak == pytest.approx(v_front, rel=0.03)
    # the peak sits on the front: within 3 cells of the alpha_s midpoint crossing
    a_mid = 0.5 * (0.8 + np.median(ds.alpha_s.values[20:60, -1]))
    assert abs(peaks[-1] - crossing(x, ds.alpha_s.values[:, -1], a_mid)) < 3 * (x[1] - x[0])


def test_compaction_wave_surface_temperature_bounds(compaction):
    ds = compaction
    T, Tc = ds.T_ps.values, T_core(ds.p.values)
    assert np.all(T >= Tc - 1e-9 * Tc) and Tc.min() > 0
    k = -1
    i_peak = int(np.argmax(T[:, k]))
    excess_peak = T[i_peak, k] - Tc[i_peak, k]
    assert excess_peak > 50.0  # A = 3e4: a strong hot spot at the front (physics.md 5.7, 11)
    # behind the front the surface cools towards the core: 20 cells behind the excess is a fraction of the peak's
    behind = i_peak - 20
    assert T[behind, k] - Tc[behind, k] < 0.35 * excess_peak
    # and keeps relaxing with time: a cell passed early is cooler at the end than just after the front left it
    i_cell = i_peak - 40
    k_pass = int(np.argmax(T[i_cell, :]))
    assert T[i_cell, k] < T[i_cell, k_pass]


def test_closed_form_rewrites_of_the_pore_model():
    """The solver's division-free forms equal the textbook expressions of physics.md 5.1, 5.2, 5.5."""
    from solver.hotspot import compaction_coefficient, compaction_heating, pore_geometry, radius_rate_factor

    rng = np.random.default_rng(5)
    g1, pi1, g2, pi2 = 5.5, 3.1139e9, 1.4, 0.0
    for _ in range(200):
        a = rng.uniform(0.55, 0.99)
        p = 10 ** rng.uniform(5, 9)
        rs, rg = 1903.0 * rng.uniform(1, 1.05), 1.16 * rng.uniform(1, 8)
        n_pores = 10 ** rng.uniform(13, 15)
        ag = 1 - a
        # K from eq. (1e) with rho_k c_k^2 = g_k (p + pi_k)
        zs, zg = g1 * (p + pi1), g2 * (p + pi2)
        K = (zg - zs) / (zs / a + zg / ag)
        assert compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2) == pytest.approx(K, rel=1e-13)
        assert radius_rate_factor(a, p, g1, pi1, g2, pi2) == pytest.approx(1 - K / ag, rel=1e-12)
        R, Re, V3 = pore_geometry(ag, n_pores)
        assert R == pytest.approx((3 * ag / (4 * math.pi * n_pores)) ** (1 / 3), rel=1e-13)
        assert Re == pytest.approx((3 / (4 * math.pi * n_pores)) ** (1 / 3), rel=1e-13)
        assert V3 == pytest.approx(Re ** 3 - R ** 3, rel=1e-11)
        beta, div = rng.uniform(1e5, 1e7), -10 ** rng.uniform(2, 5)
        Rdot = -R * div / 3 * (1 - K / ag)
        assert compaction_heating(beta, div, a, p, g1, pi1, g2, pi2) == pytest.approx(
            beta * Rdot * 4 * math.pi * R ** 2 * n_pores, rel=1e-11)
        assert compaction_heating(beta, -div, a, p, g1, pi1, g2, pi2) == 0.0  # re-expansion heats nothing


def test_lane_kernel_matches_the_scalar_model():
    """hotspot_step (the lane-wise kernel the time loop runs) gives the T_ps and rate of the scalar model of
    physics.md 5.3-5.6 and 6.1, lane by lane, on random compacting, expanding and unheated states."""
    from pathlib import Path

    from pipeline.config import load_config
    from pipeline.simulate import solver_params
    from solver import state as S
    from solver.configuration import configuration_constants, configuration_pressure, configuration_pressure_c
    from solver.hotspot import ROUNDOFF_COMPRESSION, pore_geometry, radius_rate_factor
    from solver.integrate import hotspot_buffers, hotspot_step, record_frame
    from solver.scheme import primitive_buffers

    prm = solver_params(load_config(Path(__file__).resolve().parents[1] / "configs" / "paper.yaml"))
    rng = np.random.default_rng(8)
    nx, nl = 6, 11
    W = primitive_buffers(nx + 2 * S.NG, nl)
    inner = slice(S.NG, S.NG + nx)
    W[S.W_A][inner] = rng.uniform(0.6, 0.98, (nx, nl))
    W[S.W_RS][inner] = 1903.0 * rng.uniform(1.0, 1.01, (nx, nl))
    W[S.W_RG][inner] = 1.16 * rng.uniform(1.0, 8.0, (nx, nl))
    W[S.W_P][inner] = 10 ** rng.uniform(5, 7.6, (nx, nl))
    W[S.W_NG][inner] = 1.392e14 / 1500.0 * rng.uniform(0.9, 1.1, (nx, nl))
    W[S.W_EHS][inner] = np.where(rng.random((nx, nl)) < 0.2, 0.0, 10 ** rng.uniform(0, 3.5, (nx, nl)))
    W[S.W_EHS][S.NG + 1] = 0.0  # a cell without heat in any lane (the closure's passes are skipped there)
    div = -10 ** rng.uniform(2, 6, (nx, nl)) * np.where(rng.random((nx, nl)) < 0.3, -1.0, 1.0)
    smax = np.full(nl, 3000.0)
    T_ig = np.array([600.0, 650.0])
    T_ps = np.zeros((nx, nl))
    acc = [np.zeros((2, nx, nl)) for _ in range(3)]
    beta_cache, beta_ok = np.full((nx, nl), np.nan), np.full(nx, 7, dtype=np.int8)
    hotspot_step(W, div, np.zeros(nl), np.ones(nl, dtype=np.bool_), T_ps, T_ig, acc[0], acc[1], acc[2],
                 np.zeros(nx, dtype=np.int8), np.zeros((nx, nl)), np.zeros(nl), np.zeros((nx, nl)),
                 np.zeros((nx, nl)), np.zeros((nx, nl)), hotspot_buffers(nl), smax, beta_cache, beta_ok, prm)
    # the rate is evaluated where it is recorded, from T_ps and the primitives
    frames = np.full((1, 1, nx, nl), np.nan)
    record_frame(frames, 0, np.array([S.F_RATE]), W, T_ps, np.zeros(nl, dtype=np.int32), prm, 0, nl)
    rate = frames[0, 0]
    # the beta_s left for the next step's first stage: flagged exactly in the cells with heat, and the same
    # bits as the stage's own evaluation (configuration_pressure_c) - a cached value must change nothing
    heated = (W[S.W_EHS][inner] > 0).any(axis=1)
    assert np.array_equal(beta_ok, heated.astype(np.int8)) and heated.any() and not heated.all()
    for j in np.where(heated)[0]:
        for r in range(nl):
            a, rs = W[S.W_A][S.NG + j, r], W[S.W_RS][S.NG + j, r]
            assert beta_cache[j, r] == configuration_pressure_c(a, rs, prm.A_B, prm.m_B, prm.n_B, prm.a0_B,
                                                                *configuration_constants(prm.m_B, prm.a0_B))
    excess = T_ps - T_core(W[S.W_P][inner])
    # every branch is exercised: no heat (T_ps = T_c), filled shells and thin layers, mild to strong excess
    assert (np.abs(excess) < 1e-9).any() and (excess > 1.0).sum() >= 10 and excess.max() > 10.0
    for j in range(nx):
        for r in range(nl):
            a, rs, rg, p = (W[k][S.NG + j, r] for k in (S.W_A, S.W_RS, S.W_RG, S.W_P))
            rho = a * rs + (1 - a) * rg
            T_c = T_core(p)
            R, Re, _ = pore_geometry(1 - a, rho * W[S.W_NG][S.NG + j, r])
            d = div[j, r]
            compacting = d < -ROUNDOFF_COMPRESSION / prm.dx * smax[r]
            Rdot = -R * d / 3 * radius_rate_factor(a, p, 5.5, 3.1139e9, 1.4, 0.0) if compacting else 0.0
            A_h = configuration_pressure(a, rs, 3.0e4, 1.01, 1.4, 0.5) * Rdot / (0.4538 * 5.0)
            expected, _ = pore_surface_temperature(T_c, W[S.W_EHS][S.NG + j, r] / 1212.1, A_h, R, Re, 5.0)
            assert T_ps[j, r] == pytest.approx(expected, rel=1e-11), (j, r)
            Y_g = (1 - a) * rg / rho
            assert rate[j, r] == pytest.approx(Y_g * 5e19 * math.exp(-2.65e4 / expected), rel=1e-10)
