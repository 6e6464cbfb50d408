"""Flow solver against exact solutions: shock tubes, advection, piston jumps, Wood speed (physics.md 9.1-9.6)."""
import numpy as np
import pytest

from flowcases import config, crossing, front_speed, run
from pipeline.run.simulate import deterministic_dataset
from reference.exact_riemann import SGState, sample, star_state
from reference.jump import Phase, piston_jump, wood_speed

CELLS = (200, 400, 800)


def _exact(cfg, x):
    ini, m = cfg.initial, cfg.materials
    # pure-phase limit: the left material is the "solid" slot, the right one the "gas" slot unless both are equal
    left = SGState(ini.left.rho_s if ini.left.alpha_s > 0.5 else ini.left.rho_g, ini.left.u, ini.left.p,
                   m.solid.gamma if ini.left.alpha_s > 0.5 else m.gas.gamma,
                   m.solid.p_inf if ini.left.alpha_s > 0.5 else m.gas.p_inf)
    right = SGState(ini.right.rho_s if ini.right.alpha_s > 0.5 else ini.right.rho_g, ini.right.u, ini.right.p,
                    m.solid.gamma if ini.right.alpha_s > 0.5 else m.gas.gamma,
                    m.solid.p_inf if ini.right.alpha_s > 0.5 else m.gas.p_inf)
    rho, u, p = sample(left, right, x, cfg.time.t_end, ini.x0)
    return left, right, {"rho": rho, "u": u, "p": p}


def _l1(name, order, cells):
    ds = run(name, model__order=order, model__cfl=0.5 if order == 2 else 0.8, grid__cells=cells)
    cfg = config(name, grid__cells=cells)
    x = ds.x.values
    _, _, ex = _exact(cfg, x)
    dx = cfg.dx
    return {v: np.sum(np.abs(ds[v].isel(t=-1).values - ex[v])) * dx / (np.sum(np.abs(ex[v])) * dx)
            for v in ("p", "u", "rho")}


@pytest.mark.parametrize("name", ["toro_test1", "water_air_shock_tube"])
def test_shock_tube_convergence(name):
    """Observed L1 orders >= 0.5 (first) / 0.65 (second order), and second order beats first."""
    err = {(o, n): _l1(name, o, n) for o in (1, 2) for n in CELLS}
    for v in ("p", "u", "rho"):
        for o, min_rate in ((1, 0.5), (2, 0.65)):
            e = np.array([err[(o, n)][v] for n in CELLS])
            rates = np.log2(e[:-1] / e[1:])
            print(name, v, "order", o, "L1", e, "rates", rates)
            assert np.all(rates >= min_rate), (name, v, o, e, rates)
        for n in CELLS:
            assert err[(2, n)][v] < err[(1, n)][v], (name, v, n)


@pytest.mark.parametrize("name", ["toro_test1", "water_air_shock_tube"])
def test_shock_tube_plateaus_and_contact(name):
    """At 800 cells: star plateaus within 2 %, contact within 2 cells of the exact position."""
    cfg = config(name, grid__cells=800)
    ds = run(name, model__order=2, model__cfl=0.5, grid__cells=800)
    left, right, _ = _exact(cfg, ds.x.values)
    st = star_state(left, right)
    x = ds.x.values
    t = cfg.time.t_end
    xc = cfg.initial.x0 + st["u_star"] * t
    # middle of each star region, away from the waves: between the left wave tail and the contact
    tail = cfg.initial.x0 + (st["left_speeds"][-1] if st["left_wave"] == "rarefaction" else st["left_speeds"][0]) * t
    shock = cfg.initial.x0 + st["right_speeds"][0] * t
    mid_l = (x > tail + 0.25 * (xc - tail)) & (x < xc - 0.25 * (xc - tail))
    mid_r = (x > xc + 0.25 * (shock - xc)) & (x < shock - 0.25 * (shock - xc))
    p = ds.p.isel(t=-1).values
    u = ds.u.isel(t=-1).values
    rho = ds.rho.isel(t=-1).values
    assert np.median(p[mid_l]) == pytest.approx(st["p_star"], rel=0.02)
    assert np.median(u[mid_l]) == pytest.approx(st["u_star"], rel=0.02)
    assert np.median(rho[mid_l]) == pytest.approx(st["rho_star_left"], rel=0.02)
    assert np.median(rho[mid_r]) == pytest.approx(st["rho_star_right"], rel=0.02)
    level = 0.5 * (st["rho_star_left"] + st["rho_star_right"])
    window = (x > xc - 0.1 * (xc - tail)) & (x < xc + 0.5 * (shock - xc))
    x_num = crossing(x[window], rho[window], level)
    assert abs(x_num - xc) <= 2 * cfg.dx, (x_num, xc)
    assert ds.alpha_s.min() > 0 and ds.alpha_s.max() < 1 and (p > 0).all()


@pytest.mark.parametrize("order", [1, 2])
def test_interface_advection_keeps_p_and_u_uniform(order):
    """physics.md 9.3: p and u stay uniform to 1e-7 relative; the interface arrives at 0.8 m +- 2 cells."""
    cfg = config("interface_advection")
    ds = run("interface_advection", model__order=order, model__cfl=0.5 if order == 2 else 0.8)
    p = ds.p.isel(t=-1).values
    u = ds.u.isel(t=-1).values
    assert np.max(np.abs(p / 1e5 - 1)) < 1e-7
    assert np.max(np.abs(u / 1000 - 1)) < 1e-7
    centre = crossing(ds.x.values, ds.alpha_s.isel(t=-1).values, 0.5)
    assert abs(centre - 0.8) <= 2 * cfg.dx


def _mixture_phases(cfg):
    m, a = cfg.materials, cfg.initial.alpha_s
    return [Phase(m.solid.gamma, m.solid.p_inf, m.solid.rho, a, m.solid.cv),
            Phase(m.gas.gamma, m.gas.p_inf, m.gas.rho, 1 - a, m.gas.cv)]


def _piston_measure(name, cells, order=2):
    cfg = config(name, grid__cells=cells, model__order=order, model__cfl=0.5 if order == 2 else 0.8)
    ds = run(name, grid__cells=cells, model__order=order, model__cfl=0.5 if order == 2 else 0.8)
    jump = piston_jump(_mixture_phases(cfg), cfg.initial.p, cfg.boundary.left.velocity)
    p_end = ds.p.isel(t=-1).values
    level = 0.5 * (cfg.initial.p + jump["p1"])
    sigma = front_speed(ds, "p", level, cfg.time.t_end / 2)
    x_front = crossing(ds.x.values, p_end, level)
    plateau = (ds.x.values > 0.25 * x_front) & (ds.x.values < 0.75 * x_front)
    return sigma, float(np.median(p_end[plateau])), jump, ds


@pytest.mark.parametrize("name", ["hmx_air_compaction", "epoxy_spinel_piston"])
def test_piston_front_speed_and_plateau(name):
    """Front speed and plateau pressure within 5 % of the phase-Hugoniot jump; 200 and 400 cells within 1 %."""
    s200, p200, jump, _ = _piston_measure(name, 200)
    s400, p400, _, _ = _piston_measure(name, 400)
    print(name, "sigma", s200, s400, "jump", jump["sigma"], "p1", p200, p400, "jump", jump["p1"])
    assert s200 == pytest.approx(jump["sigma"], rel=0.05)
    assert p200 == pytest.approx(jump["p1"], rel=0.05)
    assert s400 == pytest.approx(s200, rel=0.01)
    assert p400 == pytest.approx(p200, rel=0.01)


def test_hmx_air_compaction_state_behind_the_front():
    """Behind the compaction front alpha_s rises well above 0.8 and stays inside (0, 1); first order agrees."""
    s2, p2, jump, ds = _piston_measure("hmx_air_compaction", 200, order=2)
    s1, p1, _, _ = _piston_measure("hmx_air_compaction", 200, order=1)
    assert s1 == pytest.approx(s2, rel=0.01) and p1 == pytest.approx(p2, rel=0.01)
    a = ds.alpha_s.isel(t=-1).values
    assert a.max() < 1 and a.min() >= 0.8 - 1e-9  # the frozen-speed precursor ahead moves alpha_s by ~1e-11
    assert np.median(a[20:60]) == pytest.approx(jump["alpha_k1"][0], abs=0.03)


def test_acoustic_limit_travels_at_the_wood_speed():
    """physics.md 9.6: a 0.01 m/s piston launches a wave at c_W (21.44 m/s), not at the frozen 3000 m/s."""
    cfg = config("acoustic_limit", grid__cells=100)
    ds = run("acoustic_limit", grid__cells=100)
    c_w = wood_speed(_mixture_phases(cfg), cfg.initial.p)
    u = ds.u
    sigma = front_speed(ds, "u", 0.5 * cfg.boundary.left.velocity, cfg.time.t_end / 2)
    print("acoustic front", sigma, "Wood", c_w)
    assert sigma == pytest.approx(c_w, rel=0.01)
    assert float(u.isel(t=-1).max()) == pytest.approx(cfg.boundary.left.velocity, rel=0.05)


def _l1_of(name, cells, **options):
    """Relative L1 errors of p, u, rho against the exact solution at t_end, second order, with options."""
    ds = run(name, grid__cells=cells, **options)
    cfg = config(name, grid__cells=cells)
    _, _, ex = _exact(cfg, ds.x.values)
    return {v: np.sum(np.abs(ds[v].isel(t=-1).values - ex[v])) / np.sum(np.abs(ex[v])) for v in ("p", "u", "rho")}


@pytest.mark.parametrize("name, cells", [("toro_test1", 400), ("water_air_shock_tube", 500)])
def test_van_leer_limiter_in_a_flow_run(name, cells):
    """``limiter: vanleer`` against the exact Riemann solution (physics.md 9.1, 9.2): within 1 % in L1 for p, u
    and rho, and closer than minmod in every variable, as a less dissipative limiter must be on these
    problems (minmod 0.31-0.89 %, van Leer 0.21-0.76 % at these resolutions).  The option not reaching the
    kernels (equal errors), or a van Leer slope that is not limited (oscillations at the shock), fails."""
    mm = _l1_of(name, cells)
    vl = _l1_of(name, cells, model__limiter="vanleer")
    for v in ("p", "u", "rho"):
        assert vl[v] < 0.01, (v, vl)
        assert vl[v] < 0.95 * mm[v], (v, vl, mm)
    ds = run(name, grid__cells=cells, model__limiter="vanleer")
    assert ds.alpha_s.min() > 0 and ds.alpha_s.max() < 1 and (ds.p > 0).all()
    # no new extrema: the pressure stays within the initial states' range (a TVD limiter)
    cfg = config(name)
    p_lo, p_hi = sorted((cfg.initial.left.p, cfg.initial.right.p))
    assert float(ds.p.min()) >= p_lo * (1 - 1e-6) and float(ds.p.max()) <= p_hi * (1 + 1e-6)


def test_hugoniot_star_states_in_the_compaction_wave():
    """``star_state: hugoniot`` (physics.md 4.2 option): on the HMX-air compaction wave the per-face compressions
    are ~1.02, where the phase Hugoniot and isentrope agree to third order, so front speed, plateau pressure and
    compacted alpha_s agree with the isentrope run to 1e-4 (physics.md 11) and with the phase-Hugoniot jump of
    physics.md 9.5 to 5 %; on the water-air tube the plateaus stay within 2 % of the exact solution.  The
    option not reaching the kernels (the same bits as the isentrope run), or a wrong Hugoniot branch (which
    moves the jump by far more than 1e-4), fails."""
    cfg = config("hmx_air_compaction")
    jump = piston_jump(_mixture_phases(cfg), 1e5, cfg.boundary.left.velocity)
    out = {}
    for star in ("isentrope", "hugoniot"):
        ds = run("hmx_air_compaction", model__star_state=star)
        a_1 = float(np.median(ds.alpha_s.values[20:60, -1]))
        s = front_speed(ds, "alpha_s", 0.5 * (0.8 + a_1), cfg.time.t_end / 2)
        out[star] = (s, float(np.median(ds.p.values[20:60, -1])), a_1, ds.p.values)
    (s_i, p_i, a_i, P_i), (s_h, p_h, a_h, P_h) = out["isentrope"], out["hugoniot"]
    assert not np.array_equal(P_i, P_h)
    assert s_h == pytest.approx(s_i, rel=1e-4) and p_h == pytest.approx(p_i, rel=1e-4)
    assert a_h == pytest.approx(a_i, abs=1e-4)
    assert s_h == pytest.approx(jump["sigma"], rel=0.05) and p_h == pytest.approx(jump["p1"], rel=0.05)
    err = _l1_of("water_air_shock_tube", 500, model__star_state="hugoniot")
    assert max(err.values()) < 0.01, err
