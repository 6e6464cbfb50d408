"""Tests of the independent reference solvers in ``tests/reference/``.

The reference solvers (exact stiffened-gas Riemann solver, phase-Hugoniot
piston jump) are checked against numbers that do not come from them:

* Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics* (3rd ed.),
  Table 4.3 (exact star values of Tests 1-5, ideal gas gamma = 1.4);
* physics.md Sec. 9.1, 9.2, 9.4-9.7 and Sec. 1.1 (values [D] of the spec);
* conservation identities (Rankine-Hugoniot, Riemann invariants, isentropes,
  integral conservation of the sampled weak solution, mixture energy jump).

Published values are compared with a tolerance derived from the number of
digits quoted: ``|x - ref| <= ulps * (unit in the last quoted digit)``, with
``ulps = 0.5`` (i.e. the value must round to the quoted one) unless stated.
"""
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from reference.exact_riemann import SGState, sample, star_state
from reference.jump import (
    Phase,
    frozen_speed,
    hugoniot_volume_ratio,
    phase_energy,
    piston_jump,
    wood_speed,
)


def assert_digits(value, ref: str, ulps: float = 0.5, scale: float = 1.0):
    """Assert ``value/scale`` agrees with the decimal string ``ref`` to ``ulps`` units of its last digit."""
    d = Decimal(ref)
    unit = float(Decimal(1).scaleb(d.as_tuple().exponent))
    err = abs(value / scale - float(d))
    assert err <= ulps * unit * (1.0 + 1e-12), (
        f"value {value / scale!r} vs quoted {ref} (|diff| = {err:.3g}, allowed {ulps * unit:.3g})"
    )


def _energy(rho, u, p, g, pi):
    """Total energy per unit volume, E = (p + g pi)/(g-1) + rho u^2/2 (physics.md Sec. 2)."""
    return (p + g * pi) / (g - 1.0) + 0.5 * rho * u * u


def _fluxes(rho, u, p, g, pi):
    E = _energy(rho, u, p, g, pi)
    return np.array([rho * u, rho * u * u + p, (E + p) * u])


def _cons(rho, u, p, g, pi):
    return np.array([rho, rho * u, _energy(rho, u, p, g, pi)])


# --------------------------------------------------------------------------------------------
# Exact Riemann solver: Toro Table 4.3 (gamma = 1.4)
# --------------------------------------------------------------------------------------------
TORO = {
    # name: (left (rho,u,p), right (rho,u,p), {key: quoted string}, ulps)
    "test1": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1),
              {"p_star": "0.30313", "u_star": "0.92745", "rho_star_left": "0.42632",
               "rho_star_right": "0.26557"}, 0.5),
    "test2": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), {"p_star": "0.00189"}, 0.5),
    "test3": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), {"p_star": "460.894", "u_star": "19.5975"}, 0.5),
    "test4": ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), {"p_star": "46.0950", "u_star": "-6.19633"}, 0.5),
    # Test 5's initial data are themselves the rounded star states of Tests 3 and 4, so the exact
    # solution of the rounded data differs from Toro's table in the last digit (p* = 1691.647,
    # u* = 8.689774): allow 1 unit of the last quoted digit for p*, 3 for u*.
    "test5": ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950),
              {"p_star": "1691.64", "u_star": "8.68975"}, None),
}


@pytest.mark.parametrize("name", sorted(TORO))
def test_toro_star_values(name):
    (L, R, ref, ulps) = TORO[name]
    s = star_state(SGState(*L, gamma=1.4), SGState(*R, gamma=1.4))
    for key, val in ref.items():
        if ulps is None:
            assert_digits(s[key], val, ulps={"p_star": 1.0, "u_star": 3.0}[key])
        else:
            assert_digits(s[key], val, ulps=ulps)


def test_toro_test1_wave_structure_and_spec_digits():
    """Toro Test 1 with the extra digits of physics.md 9.1; shock speed 1.75216."""
    s = star_state(SGState(1.0, 0.0, 1.0), SGState(0.125, 0.0, 0.1))
    assert s["left_wave"] == "rarefaction" and s["right_wave"] == "shock"
    assert_digits(s["p_star"], "0.303130")
    assert_digits(s["u_star"], "0.927453")
    assert_digits(s["rho_star_left"], "0.426319")
    assert_digits(s["rho_star_right"], "0.265574")
    assert_digits(s["right_speeds"][0], "1.75216")
    assert s["contact_speed"] == s["u_star"]


def test_toro_test2_symmetric():
    s = star_state(SGState(1.0, -2.0, 0.4), SGState(1.0, 2.0, 0.4))
    assert abs(s["u_star"]) < 1e-12
    assert s["left_wave"] == s["right_wave"] == "rarefaction"
    assert s["rho_star_left"] == pytest.approx(s["rho_star_right"], rel=1e-12)


def test_vacuum_raises():
    # 2 c_L/(g-1) + 2 c_R/(g-1) = 7.48 < u_R - u_L = 40: vacuum (pressure positivity) condition violated
    with pytest.raises(ValueError):
        star_state(SGState(1.0, -20.0, 0.4), SGState(1.0, 20.0, 0.4))


# --------------------------------------------------------------------------------------------
# Water-air shock tube, physics.md 9.2 (two different materials)
# --------------------------------------------------------------------------------------------
WATER = dict(gamma=4.4, p_inf=6e8)


def test_water_air_tube():
    water = SGState(1000.0, 0.0, 1e9, **WATER)
    air = SGState(50.0, 0.0, 1e5, gamma=1.4)
    s = star_state(water, air)
    assert s["left_wave"] == "rarefaction" and s["right_wave"] == "shock"
    assert_digits(s["p_star"], "1.41905e7")
    assert_digits(s["u_star"], "482.610")
    assert_digits(s["rho_star_left"], "804.445")
    assert_digits(s["rho_star_right"], "288.168")
    assert_digits(s["right_speeds"][0], "583.928")
    head, tail = s["left_speeds"]
    assert_digits(head, "-2653.30")
    assert_digits(tail, "-1350.25")
    t, x0 = 240e-6, 0.7
    assert_digits(x0 + s["u_star"] * t, "0.81583")
    assert_digits(x0 + s["right_speeds"][0] * t, "0.84014")
    assert_digits(x0 + head * t, "0.06321")
    assert_digits(x0 + tail * t, "0.37594")


def test_water_air_tube_light_air():
    s = star_state(SGState(1000.0, 0.0, 1e9, **WATER), SGState(1.0, 0.0, 1e5, gamma=1.4))
    assert_digits(s["p_star"], "4.79691e5")
    assert_digits(s["u_star"], "491.974")


def test_mirror_symmetry_two_materials():
    """Reflecting x -> -x swaps sides and flips velocities (different materials on each side)."""
    L = SGState(1000.0, 30.0, 1e9, **WATER)
    R = SGState(50.0, -10.0, 1e5, gamma=1.4)
    a = star_state(L, R)
    b = star_state(SGState(R.rho, -R.u, R.p, R.gamma, R.p_inf), SGState(L.rho, -L.u, L.p, L.gamma, L.p_inf))
    assert b["p_star"] == pytest.approx(a["p_star"], rel=1e-12)
    assert b["u_star"] == pytest.approx(-a["u_star"], rel=1e-12)
    assert b["rho_star_left"] == pytest.approx(a["rho_star_right"], rel=1e-12)
    x = np.linspace(-1.0, 1.0, 401)
    ra, ua, pa = sample(L, R, x, 1e-4)
    rb, ub, pb = sample(SGState(R.rho, -R.u, R.p, R.gamma, R.p_inf),
                        SGState(L.rho, -L.u, L.p, L.gamma, L.p_inf), -x, 1e-4)
    np.testing.assert_allclose(rb, ra, rtol=1e-10)
    np.testing.assert_allclose(ub, -ua, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(pb, pa, rtol=1e-10)


# --------------------------------------------------------------------------------------------
# sample(): Rankine-Hugoniot, fan continuity, characteristics, integral conservation
# --------------------------------------------------------------------------------------------
CASES = {
    "toro1": (SGState(1.0, 0.0, 1.0), SGState(0.125, 0.0, 0.1)),
    "toro3": (SGState(1.0, 0.0, 1000.0), SGState(1.0, 0.0, 0.01)),
    "toro4": (SGState(1.0, 0.0, 0.01), SGState(1.0, 0.0, 100.0)),
    "toro5": (SGState(5.99924, 19.5975, 460.894), SGState(5.99242, -6.19633, 46.0950)),
    "water_air": (SGState(1000.0, 0.0, 1e9, **WATER), SGState(50.0, 0.0, 1e5)),
    "air_water": (SGState(50.0, 0.0, 1e5), SGState(1000.0, 0.0, 1e9, **WATER)),
    "water_air_collide": (SGState(1000.0, 300.0, 1e5, **WATER), SGState(1.0, -100.0, 1e5)),
}


def _side(case, name):
    L, R = CASES[case]
    return L if name == "left" else R


@pytest.mark.parametrize("case", sorted(CASES))
def test_sample_rankine_hugoniot_and_fans(case):
    L, R = CASES[case]
    s = star_state(L, R)
    t, x0 = 1.0, 0.0
    scale = max(abs(v) for v in s["left_speeds"] + s["right_speeds"])
    eps = 1e-9 * scale
    for name, sign in (("left", -1.0), ("right", +1.0)):
        K = _side(case, name)
        g, pi = K.gamma, K.p_inf
        if s[f"{name}_wave"] == "shock":
            (S,) = s[f"{name}_speeds"]
            rho, u, p = sample(L, R, np.array([S - eps, S + eps]), t, x0)
            # ahead/behind states as sampled
            a = 1 if sign > 0 else 0     # index of the undisturbed side
            b = 1 - a
            assert (rho[a], u[a], p[a]) == (K.rho, K.u, K.p)
            assert p[b] == s["p_star"] and u[b] == s["u_star"]
            Ua, Ub = _cons(rho[a], u[a], p[a], g, pi), _cons(rho[b], u[b], p[b], g, pi)
            Fa, Fb = _fluxes(rho[a], u[a], p[a], g, pi), _fluxes(rho[b], u[b], p[b], g, pi)
            # RH: F(U_b) - F(U_a) = S (U_b - U_a), for mass, momentum and energy
            ref = np.abs(Fa) + np.abs(Fb) + np.abs(S) * (np.abs(Ua) + np.abs(Ub))
            np.testing.assert_array_less(np.abs((Fb - Fa) - S * (Ub - Ua)), 1e-10 * ref)
        else:
            head, tail = s[f"{name}_speeds"]
            # continuity at head and tail
            for w in (head, tail):
                rho, u, p = sample(L, R, np.array([w - eps, w + eps]), t, x0)
                np.testing.assert_allclose(rho[0], rho[1], rtol=1e-6)
                np.testing.assert_allclose(u[0], u[1], rtol=1e-6, atol=1e-6 * scale)
                np.testing.assert_allclose(p[0] + pi, p[1] + pi, rtol=1e-6)
            # inside the fan: the C-/C+ characteristic passes through the origin (u -/+ c = x/t),
            # isentrope (p+pi)/rho^g and Riemann invariant u +/- 2c/(g-1) are those of side K
            xi = np.linspace(min(head, tail), max(head, tail), 41)[1:-1]
            rho, u, p = sample(L, R, xi, t, x0)
            c = np.sqrt(g * (p + pi) / rho)
            np.testing.assert_allclose(u + sign * c, xi, rtol=1e-10, atol=1e-10 * scale)
            np.testing.assert_allclose((p + pi) / rho ** g, (K.p + pi) / K.rho ** g, rtol=1e-10)
            np.testing.assert_allclose(u - sign * 2 * c / (g - 1), K.u - sign * 2 * K.c / (g - 1),
                                       rtol=1e-10, atol=1e-10 * scale)
    # contact: u and p continuous, density jumps
    rho, u, p = sample(L, R, np.array([s["u_star"] - eps, s["u_star"] + eps]), t, x0)
    assert u[0] == u[1] == s["u_star"] and p[0] == p[1] == s["p_star"]
    assert rho[0] == s["rho_star_left"] and rho[1] == s["rho_star_right"]


@pytest.mark.parametrize("case", ["toro1", "toro3", "water_air", "air_water", "water_air_collide"])
def test_sample_integral_conservation(case):
    """The sampled field is a weak solution: d/dt int U dx = F(x_a) - F(x_b) before waves reach the ends."""
    L, R = CASES[case]
    s = star_state(L, R)
    x0, t = 0.0, 1.0
    lo = min(s["left_speeds"]) * t
    hi = max(s["right_speeds"]) * t
    xa, xb = lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)
    n = 400_000
    edges = np.linspace(xa, xb, n + 1)
    xc = 0.5 * (edges[1:] + edges[:-1])
    dx = edges[1] - edges[0]
    rho, u, p, side = sample(L, R, xc, t, x0, return_side=True)
    g = np.where(side == 0, L.gamma, R.gamma)
    pi = np.where(side == 0, L.p_inf, R.p_inf)
    rho0, u0, p0, side0 = sample(L, R, xc, 0.0, x0, return_side=True)
    g0 = np.where(side0 == 0, L.gamma, R.gamma)
    pi0 = np.where(side0 == 0, L.p_inf, R.p_inf)
    I1 = _cons(rho, u, p, g, pi).sum(axis=1) * dx
    I0 = _cons(rho0, u0, p0, g0, pi0).sum(axis=1) * dx
    FL = _fluxes(L.rho, L.u, L.p, L.gamma, L.p_inf)
    FR = _fluxes(R.rho, R.u, R.p, R.gamma, R.p_inf)
    expected = t * (FL - FR)
    U_scale = (np.abs(_cons(rho, u, p, g, pi)).max(axis=1) * (xb - xa)
               + t * (np.abs(FL) + np.abs(FR)))
    # midpoint rule with a handful of discontinuities: error O(dx) per jump
    np.testing.assert_array_less(np.abs((I1 - I0) - expected), 2e-5 * U_scale)


def test_sample_vectorised_and_t0():
    L, R = CASES["water_air"]
    x = np.linspace(0.0, 1.0, 11)
    rho, u, p = sample(L, R, x, 0.0, 0.55)
    assert np.all(rho[x < 0.55] == L.rho) and np.all(rho[x >= 0.55] == R.rho)
    rho, u, p = sample(L, R, x, 240e-6, 0.7)
    assert rho.shape == u.shape == p.shape == x.shape
    assert np.all(p + np.where(x < 0.81583, WATER["p_inf"], 0.0) > 0)


@settings(max_examples=60, deadline=None)
@given(
    rl=st.floats(0.1, 2000.0), rr=st.floats(0.1, 2000.0),
    ul=st.floats(-3000.0, 3000.0), ur=st.floats(-3000.0, 3000.0),
    pl=st.floats(1.0, 1e10), pr=st.floats(1.0, 1e10),
    gl=st.sampled_from([(1.4, 0.0), (4.4, 6e8), (5.5, 3.1139e9), (1.67, 1e5)]),
    gr=st.sampled_from([(1.4, 0.0), (4.4, 6e8), (5.5, 3.1139e9), (1.67, 1e5)]),
)
def test_star_state_jump_relations_property(rl, rr, ul, ur, pl, pr, gl, gr):
    """For random (multi-material) data, each side's star state obeys RH (shock) or isentrope +
    Riemann invariant (rarefaction) with the same p*, u*."""
    L = SGState(rl, ul, pl, *gl)
    R = SGState(rr, ur, pr, *gr)
    try:
        s = star_state(L, R)
    except ValueError:
        # vacuum/cavitation claimed; for equal p_inf check Toro's pressure-positivity condition
        # (eq. 4.40, in shifted pressure) independently: du >= 2 c_L/(g_L-1) + 2 c_R/(g_R-1)
        if L.p_inf == R.p_inf:
            assert R.u - L.u >= (2 * L.c / (L.gamma - 1) + 2 * R.c / (R.gamma - 1)) * (1 - 1e-12)
        return
    ps, us = s["p_star"], s["u_star"]
    for name, sign, K in (("left", -1.0, L), ("right", 1.0, R)):
        g, pi = K.gamma, K.p_inf
        rs = s[f"rho_star_{name}"]
        assert rs > 0 and s[f"pbar_star_{name}"] > 0
        if s[f"{name}_wave"] == "shock":
            assert ps > K.p
            (S,) = s[f"{name}_speeds"]
            Ua, Ub = _cons(K.rho, K.u, K.p, g, pi), _cons(rs, us, ps, g, pi)
            Fa, Fb = _fluxes(K.rho, K.u, K.p, g, pi), _fluxes(rs, us, ps, g, pi)
            ref = np.abs(Fa) + np.abs(Fb) + abs(S) * (np.abs(Ua) + np.abs(Ub))
            assert np.all(np.abs((Fb - Fa) - S * (Ub - Ua)) <= 1e-9 * ref)
            # Lax entropy condition (non-strict, with round-off slack for vanishing shocks)
            cs = np.sqrt(g * (ps + pi) / rs)
            tol = 1e-9 * (K.c + cs + abs(S))
            if sign < 0:
                assert K.u - K.c + tol >= S >= us - cs - tol
            else:
                assert K.u + K.c - tol <= S <= us + cs + tol
        else:
            assert ps <= K.p
            # p* + p_inf_K as returned (accurate near cavitation, where ps + pi loses digits)
            pbs = s[f"pbar_star_{name}"]
            assert pbs == pytest.approx(ps + pi, rel=1e-12, abs=1e-15 * abs(ps))
            assert pbs / rs ** g == pytest.approx((K.p + pi) / K.rho ** g, rel=1e-9)
            cs = np.sqrt(g * pbs / rs)
            inv = K.u - sign * 2 * K.c / (g - 1)
            assert us - sign * 2 * cs / (g - 1) == pytest.approx(inv, rel=1e-9, abs=1e-9 * (abs(inv) + K.c))


# --------------------------------------------------------------------------------------------
# Phase-Hugoniot piston jump, physics.md 9.4-9.7 and 1.1
# --------------------------------------------------------------------------------------------
def hmx_air(alpha_s=0.8):
    """PHYS preset (physics.md Sec. 2 table)."""
    return [Phase(5.5, 3.1139e9, 1903.0, alpha_s, 1212.1), Phase(1.4, 0.0, 1.1606, 1.0 - alpha_s, 718.0)]


def epoxy_spinel():
    """physics.md 9.4 (ECOGEN SG_epoxy.xml / SG_spinel.xml)."""
    return [Phase(2.43, 5.3e9, 1185.0, 0.5954), Phase(1.62, 141e9, 3622.0, 1.0 - 0.5954)]


def test_hugoniot_closed_form_endpoints():
    assert hugoniot_volume_ratio(1.4, 0.0, 1e5, 1e5) == 1.0
    # strong-shock limit (g-1)/(g+1)
    assert hugoniot_volume_ratio(1.4, 0.0, 1e5, 1e30) == pytest.approx(1.0 / 6.0, rel=1e-12)
    # Hugoniot energy relation e1 - e0 = (p1 + p0)(v0 - v1)/2 for a single SG phase
    g, pi, r0, p0, p1 = 5.5, 3.1139e9, 1903.0, 1e5, 2e9
    v0 = 1 / r0
    v1 = v0 * hugoniot_volume_ratio(g, pi, p0, p1)
    de = phase_energy(g, pi, 1 / v1, p1) - phase_energy(g, pi, r0, p0)
    assert de == pytest.approx(0.5 * (p1 + p0) * (v0 - v1), rel=1e-10)


def test_hmx_air_phys_baseline():
    j = piston_jump(hmx_air(0.8), 1e5, 60.0)
    assert_digits(j["sigma"], "358.01")
    assert_digits(j["p1"], "32.807", scale=1e6)
    assert_digits(j["alpha_k1"][0], "0.95924")
    assert_digits(j["rho1"], "1829.19")
    assert_digits(j["rho_k1"][0], "1906.62")
    assert_digits(j["rho_k1"][1], "6.842")
    assert_digits(j["T_k1"][0], "302.58")
    assert j["T_k1"][1] == pytest.approx(16695.0, rel=1e-4)   # quoted "≈ 16 695 K"
    assert j["T_k0"][0] == pytest.approx(300.0, rel=1e-4)     # cv_s chosen so T(p0, r_s0) = 300 K
    assert sum(j["alpha_k1"]) == pytest.approx(1.0, abs=1e-14)
    assert j["sigma"] >= 60.0 / 0.2  # snowplow bound sigma >= v_p / a_g0


@pytest.mark.parametrize("alpha_s, u_p, sigma, p1_mpa", [
    (0.8, 30.0, "182.09", "8.418"),
    (0.8, 100.0, "586.34", "89.38"),
    (0.75, 60.0, "287.9", None),
    (0.85, 60.0, "472.7", None),
])
def test_hmx_air_sensitivity(alpha_s, u_p, sigma, p1_mpa):
    j = piston_jump(hmx_air(alpha_s), 1e5, u_p)
    assert_digits(j["sigma"], sigma)
    if p1_mpa is not None:
        assert_digits(j["p1"], p1_mpa, scale=1e6)


@pytest.mark.parametrize("u_p, sigma, p1_gpa", [
    (500.0, "3823.7", "4.151"),
    (1000.0, "4636.4", "10.07"),
    (1500.0, "5490.3", "17.88"),
    (2000.0, "6349.0", "27.57"),
])
def test_epoxy_spinel_jump(u_p, sigma, p1_gpa):
    j = piston_jump(epoxy_spinel(), 1e5, u_p)
    assert_digits(j["sigma"], sigma)
    assert_digits(j["p1"], p1_gpa, scale=1e9)


def test_epoxy_spinel_wood_speed():
    assert_digits(wood_speed(epoxy_spinel(), 1e5), "3097.7")


def test_sound_speeds():
    ph = hmx_air(0.8)
    assert_digits(wood_speed(ph, 1e5), "21.44")
    assert_digits(frozen_speed(ph, 1e5), "2999.8")
    water_air = [Phase(4.4, 6e8, 1000.0, 0.5), Phase(1.4, 0.0, 1.0, 0.5)]
    assert_digits(wood_speed(water_air, 1e5), "23.65")
    # pure-phase limits reduce to the phase sound speed
    pure = [Phase(5.5, 3.1139e9, 1903.0, 1.0), Phase(1.4, 0.0, 1.1606, 0.0)]
    c_s = np.sqrt(5.5 * (1e5 + 3.1139e9) / 1903.0)
    assert wood_speed(pure, 1e5) == pytest.approx(c_s, rel=1e-12)
    assert frozen_speed(pure, 1e5) == pytest.approx(c_s, rel=1e-12)
    # Wood <= frozen always
    assert wood_speed(ph, 1e5) < frozen_speed(ph, 1e5)


def test_acoustic_limit():
    """physics.md 9.6: v_p = 0.01 m/s gives sigma = 21.47 m/s -> c_W = 21.44 as v_p -> 0."""
    j = piston_jump(hmx_air(0.8), 1e5, 0.01)
    assert_digits(j["sigma"], "21.47")
    j = piston_jump(hmx_air(0.8), 1e5, 1e-6)
    assert j["sigma"] == pytest.approx(wood_speed(hmx_air(0.8), 1e5), rel=1e-6)


@pytest.mark.parametrize("alpha_s, u_p", [(0.8, 60.0), (0.8, 30.0), (0.75, 100.0), (1 - 1e-8, 60.0)])
def test_mixture_energy_jump(alpha_s, u_p):
    """RH energy relation for the mixture, with e_k from the EOS (physics.md 9.5):
    e1 - e0 = (p1 + p0)(v0 - v1)/2 = u_p^2 (p1 + p0) / (2 (p1 - p0))."""
    j = piston_jump(hmx_air(alpha_s), 1e5, u_p)
    de = j["e1"] - j["e0"]
    p0, p1 = j["p0"], j["p1"]
    assert de == pytest.approx(0.5 * (p1 + p0) * (j["v0"] - j["v1"]), rel=1e-9)
    assert de == pytest.approx(u_p ** 2 * (p1 + p0) / (2 * (p1 - p0)), rel=1e-9)
    # mass and momentum: rho0 sigma = rho1 (sigma - u_p), p1 - p0 = rho0 sigma u_p
    assert j["rho0"] * j["sigma"] == pytest.approx(j["rho1"] * (j["sigma"] - u_p), rel=1e-12)
    assert p1 - p0 == pytest.approx(j["rho0"] * j["sigma"] * u_p, rel=1e-10)
    if alpha_s == 0.8 and u_p == 60.0:
        assert de == pytest.approx(1800.0, rel=0.01)  # quoted "≈ 1800 J/kg" (exact: 1811.0)


def test_pure_solid_limit():
    j = piston_jump(hmx_air(1.0 - 1e-8), 1e5, 60.0)
    assert_digits(j["sigma"], "3099.1")
    assert_digits(j["p1"], "353.95", scale=1e6)


def test_orig_contrast():
    """physics.md 9.5 ORIG contrast: p0 = 2 GPa, pi_s = 6e8, r_g0 = 1."""
    ph = [Phase(5.5, 6e8, 1903.0, 0.8, 1444.0), Phase(1.4, 0.0, 1.0, 0.2, 718.0)]
    assert_digits(wood_speed(ph, 2e9), "2270.7")
    j = piston_jump(ph, 2e9, 60.0)
    assert_digits(j["sigma"], "2351.8")
    assert_digits(j["p1"] - 2e9, "215", scale=1e6)
    assert_digits(j["alpha_k1"][0], "0.809")


def test_phase_input_forms():
    """Phases may be given as Phase, mappings or tuples."""
    a = piston_jump(hmx_air(0.8), 1e5, 60.0)
    b = piston_jump([dict(gamma=5.5, p_inf=3.1139e9, rho=1903.0, alpha=0.8, cv=1212.1),
                     (1.4, 0.0, 1.1606, 0.2, 718.0)], 1e5, 60.0)
    assert a["sigma"] == b["sigma"] and a["T_k1"] == b["T_k1"]
    with pytest.raises(ValueError):
        piston_jump([Phase(1.4, 0.0, 1.0, 0.5), Phase(1.4, 0.0, 1.0, 0.4)], 1e5, 1.0)
