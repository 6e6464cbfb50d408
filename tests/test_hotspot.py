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
    """Solid Hugoniot temperature (physics.md 5.3) derived here from the Rankine-Hugoniot energy jump
    e(p, v) - e0 + (p + p0)(v - v0)/2 = 0 with e = (p + g pi) v/(g - 1), not from the closed form of
    physics.md 2 that eos.hugoniot_volume_ratio implements: the jump is linear in v,
    v [(p + g pi)/(g - 1) + (p + p0)/2] = v0 [(p0 + g pi)/(g - 1) + (p + p0)/2], and T = (p + pi) v/((g - 1) cv)."""
    g, pi, p0, v0 = HMX["gamma"], HMX["p_inf"], HMX["p0"], 1.0 / HMX["rho0"]
    p = np.asarray(p, float)
    v = v0 * ((p0 + g * pi) / (g - 1) + 0.5 * (p + p0)) / ((p + g * pi) / (g - 1) + 0.5 * (p + p0))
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
    """T_c on the solid Hugoniot: the PHYS values of physics.md 5.3, and the Rankine-Hugoniot energy jump
    (T_core) from 1 bar to 10 GPa.  A wrong sign or a swapped (g + 1)/(g - 1) in the closed form, or the
    authors' 1/(rho - v0), fails both."""
    for p, T in ((1e5, 300.000), (32.8e6, 302.58), (0.1e9, 307.85), (1e9, 376.88)):
        assert hugoniot_temperature(p, 1e5, 1903.0, 5.5, 3.1139e9, 1212.1) == pytest.approx(T, abs=0.01)
    for p in np.geomspace(1e5, 1e10, 40):
        assert hugoniot_temperature(p, 1e5, 1903.0, 5.5, 3.1139e9, 1212.1) == pytest.approx(T_core(p), rel=1e-12)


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
    """Z exp(-T*/T) against the values of physics.md 6.1 (Z = 5e19 1/s, T* = 2.65e4 K), with the PHYS gas mass
    fraction 1.52e-4 as prefactor, and the two limits exp(0) = 1 and exp(-1).  A rate that drops the prefactor,
    uses Z = 5e-19 (the paper's typo) or exp(-T/T*) fails."""
    assert arrhenius_rate(float(T), 1.0, 5e19, 2.65e4) == pytest.approx(expected, rel=5e-4)
    assert arrhenius_rate(float(T), 1.52e-4, 5e19, 2.65e4) == pytest.approx(1.52e-4 * expected, rel=5e-4)
    assert arrhenius_rate(float(T), 2.0, 5e19, 0.0) == 1e20  # no activation barrier: prefactor * Z
    assert arrhenius_rate(float(T), 1.0, 1.0, float(T)) == pytest.approx(math.exp(-1.0), rel=1e-15)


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


def _isentropic_compaction(a, p, eps, g1, pi1, g2, pi2):
    """Compress a mixture volume V = 1 by the fraction eps with both phases on their own isentropes and one
    final pressure (the Kapila model's closure, physics.md 1.1): V_k(p') = a_k ((p + pi_k)/(p' + pi_k))^(1/g_k),
    p' from sum_k V_k(p') = 1 - eps (Brent).  Returns (alpha_s', V_g'): the new solid fraction and gas volume."""
    from scipy.optimize import brentq

    def vol(q, ak, g, pi):
        return ak * ((p + pi) / (q + pi)) ** (1.0 / g)

    q = brentq(lambda q: vol(q, a, g1, pi1) + vol(q, 1 - a, g2, pi2) - (1 - eps), p * 0.5, p * 2.0 + 1e9,
               xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    Vs, Vg = vol(q, a, g1, pi1), vol(q, 1 - a, g2, pi2)
    return Vs / (Vs + Vg), Vg


def test_closed_form_rewrites_of_the_pore_model():
    """K (eq. 1e), 1 - K/alpha_g (5.2), the pore geometry (5.1) and the E_hs source (5.5) against values
    derived independently of the solver's formulas: K and the radius rate from a small isentropic
    compression of the two phases at equal final pressure, solved numerically (central differences in the
    compression), and the geometry from its defining volumes.  A sign error in K, the wrong weights in its
    denominator (alpha_k swapped), a radius rate without the 1/3, or heating on re-expansion fails."""
    from solver.hotspot import compaction_coefficient, compaction_heating, pore_geometry, radius_rate_factor

    rng = np.random.default_rng(5)
    g1, pi1, g2, pi2 = 5.5, 3.1139e9, 1.4, 0.0
    eps = 1e-5
    for _ in range(60):
        a = rng.uniform(0.55, 0.99)
        p = 10 ** rng.uniform(5, 9)
        rs, rg = 1903.0 * rng.uniform(1, 1.05), 1.16 * rng.uniform(1, 8)
        n_pores = 10 ** rng.uniform(13, 15)
        ag = 1 - a
        # D alpha_s/Dt = K d_x u with d_x u dt = dV/V = -eps: K = -d alpha_s/eps (central difference, O(eps^2))
        a_plus, Vg_plus = _isentropic_compaction(a, p, eps, g1, pi1, g2, pi2)
        a_minus, Vg_minus = _isentropic_compaction(a, p, -eps, g1, pi1, g2, pi2)
        K = -(a_plus - a_minus) / (2 * eps)
        assert compaction_coefficient(a, rs, rg, p, g1, pi1, g2, pi2) == pytest.approx(K, rel=1e-6)
        # R^3 is proportional to the gas volume of the element (fixed pore count): D ln R/Dt = (1/3) D ln V_g/Dt,
        # and (D ln R/Dt)/(d_x u) = (1/3)(1 - K/alpha_g)
        dlnR_per_div = (math.log(Vg_plus) - math.log(Vg_minus)) / 3 / (-2 * eps)
        assert radius_rate_factor(a, p, g1, pi1, g2, pi2) / 3 == pytest.approx(dlnR_per_div, rel=1e-6)
        R, Re, V3 = pore_geometry(ag, n_pores)
        # the defining volumes: a pore of radius R per shell of radius R_e, N_g shells per unit volume
        assert 4 / 3 * math.pi * R ** 3 * n_pores == pytest.approx(ag, rel=1e-13)
        assert 4 / 3 * math.pi * Re ** 3 * n_pores == pytest.approx(1.0, rel=1e-13)
        assert 4 / 3 * math.pi * V3 * n_pores == pytest.approx(a, rel=1e-11)
        beta, div = rng.uniform(1e5, 1e7), -10 ** rng.uniform(2, 5)
        Rdot = -R * div * dlnR_per_div  # -DR/Dt under compression
        assert compaction_heating(beta, div, a, p, g1, pi1, g2, pi2) == pytest.approx(
            beta * Rdot * 4 * math.pi * R ** 2 * n_pores, rel=1e-6)
        assert compaction_heating(beta, -div, a, p, g1, pi1, g2, pi2) == 0.0  # re-expansion heats nothing


def test_lane_kernel_matches_the_scalar_model():
    """hotspot_step (the lane-wise kernel the time loop runs) gives the T_ps and rate of the scalar model of
    physics.md 5.3-5.6 and 6.1, lane by lane, on random compacting, expanding and unheated states."""
    from pathlib import Path

    from pipeline.config import load_config
    from pipeline.run.parameters import solver_params
    from solver import state as S
    from solver.configuration import configuration_constants, configuration_pressure, configuration_pressure_c
    from solver.hotspot import ROUNDOFF_COMPRESSION, pore_geometry, radius_rate_factor
    from solver.hotspot_pass import hotspot_buffers, hotspot_step
    from solver.integrate import record_frame
    from passes import shell_arguments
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
    hotspot_step(W, div, np.zeros(nl), np.zeros(nl), np.ones(nl, dtype=np.bool_), T_ps, T_ig, acc[0], acc[1],
                 acc[2], np.zeros(nx, dtype=np.int8), np.zeros((nx, nl)), np.zeros(nl), np.zeros((nx, nl)),
                 np.zeros((nx, nl)), np.zeros((nx, nl)), hotspot_buffers(nl), smax, beta_cache, beta_ok,
                 np.zeros((nx, nl)), *shell_arguments(prm, nx, nl, T_ig.size), prm)
    # the rate is evaluated where it is recorded, from T_ps and the primitives
    frames = np.full((1, 1, nx, nl), np.nan)
    U = tuple(np.zeros_like(W[0]) for _ in range(S.NVAR))  # the rate frame reads no conserved variable
    record_frame(frames, 0, np.array([S.F_RATE]), U, W, T_ps, np.zeros(nl, dtype=np.int32), prm, 0, nl)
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
