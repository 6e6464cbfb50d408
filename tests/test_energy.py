"""The energy-consistent hot-spot source and the energy audit (docs/energy.md).

Checks that can fail: the solid's dissipation on the relaxation path against a quadrature of its definition;
flow plus reservoir conserving energy to round-off on a closed box and on the piston problem (a source that
is not taken out of the flow, or taken out of one energy but not the other, breaks it); the dissipation per
unit mass behind the steady front against the closed form of the jump conditions (the paper's source fails it
by a factor of about five); the reservoir never above what the flow dissipated.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from pipeline.run.audit import isentrope_energy
from pipeline.config import ConfigError, load_config
from pipeline.run.simulate import deterministic_dataset
from solver.finite_rate import log1p_minus, solid_dissipation

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
G1, PI1 = 5.5, 3.1139e9


@pytest.mark.parametrize("a1, ares0, pr, frac", [
    (0.80, 0.80 * (2.0e6 + G1 * PI1) / (G1 - 1), 1.0e6, 0.6),     # solid above p_eq: it expands toward a_eq
    (0.95, 0.95 * (3.0e7 + G1 * PI1) / (G1 - 1), 2.8e7, 1e-4),    # a tiny step: the series branch
    (0.99, 0.99 * (1.0e7 + G1 * PI1) / (G1 - 1), 2.0e7, 0.9),     # solid below p_eq: it is compressed
])
def test_solid_dissipation_is_the_path_integral(a1, ares0, pr, frac):
    """D_s = int (p_s - p_eq) d alpha_s along e_s - e_s0 + p_eq (v_s - v_s0) = 0, by quadrature of p_s(alpha) on
    that path, against the closed form the relaxation uses."""
    a_eq = (G1 - 1) * (ares0 + pr * a1) / (G1 * (pr + PI1))
    a1n = a1 + frac * (a_eq - a1)

    def p_s(a):
        return (G1 - 1) * (ares0 - pr * (a - a1)) / a - G1 * PI1

    ref, _ = quad(lambda a: p_s(a) - pr, a1, a1n, epsabs=0, epsrel=1e-13)
    got = solid_dissipation(a1, a1n, a_eq, pr, G1, PI1)
    assert ref > 0
    assert got == pytest.approx(ref, rel=1e-8)


def test_log1p_minus_against_the_full_series():
    """ln(1 + x) - x = sum_{k >= 2} (-1)^(k+1) x^k/k, summed exactly (math.fsum, 80 terms) on both sides of the
    kernel's switch from its short series to the logarithm."""
    x = [-0.3, -1e-2 * (1 + 1e-9), -1e-2 * (1 - 1e-9), -3e-3, -1e-7, 2e-9, 4e-3, 1e-2 * (1 - 1e-9),
         1e-2 * (1 + 1e-9), 0.2]
    for v in x:
        exact = math.fsum((-1) ** (k + 1) * v ** k / k for k in range(2, 82))
        assert log1p_minus(v) == pytest.approx(exact, rel=1e-12), v
    assert log1p_minus(0.0) == 0.0


def _consistent(cells=200, t_end=24.0e-6, **sets):
    overrides = [f"grid.cells={cells}", f"time.t_end={t_end}", "time.output_interval=0.5e-6", "porosity=null",
                 "analysis.probe.t=1.0e-6", "output.fields=[alpha_s,p,T_ps,E_hs,T_c]"]
    overrides += [f"{k}={v}" for k, v in sets.items()]
    return load_config(CONFIGS / "consistent.yaml", overrides)


@pytest.fixture(scope="module")
def piston():
    cfg = _consistent()
    return cfg, deterministic_dataset(cfg)


def test_piston_problem_balance_closes_to_round_off(piston):
    """Flow plus reservoir gain exactly what crossed the piston face, at every frame; the reservoir was fed."""
    _, ds = piston
    assert float(ds.hotspot_reservoir[-1]) > 1e4  # J m-2: the source acted
    assert np.abs(ds.energy_balance_residual.values).max() < 1e-10
    assert abs(float(ds.energy_error)) < 1e-12
    # the piston's work is what it delivered less the energy the injected material carried in: positive,
    # growing, and about P1 v_p t once the wave is steady (P1 ~ 28 MPa)
    w = ds.piston_work.values
    assert (np.diff(w) > 0).all()
    assert w[-1] == pytest.approx(2.8e7 * 60.0 * float(ds.t[-1]), rel=0.05)


def test_reservoir_never_exceeds_the_dissipation(piston):
    _, ds = piston
    H, D = ds.hotspot_reservoir.values, ds.dissipated_energy.values
    scale = float(ds.solid_internal_energy_total[0] + ds.gas_internal_energy_total[0])
    assert (H - D <= 1e-12 * scale).all()
    assert int(ds.energy_budget_exceeded) == 0


def _plateau_dissipation(cfg, ds, x_lo=2.5e-3, x_hi=6.0e-3):
    """(audit, closed form) dissipation per unit mass behind the front, at the last frame.

    Closed form, from the plateau stress P1 alone: the jump's internal energy u_p^2 (P1 + p0)/(2 (P1 - p0)) less
    each phase's reversible storage along its isentrope from p0 to P1, mass-weighted."""
    m = cfg.materials
    d = ds.isel(t=-1)
    sel = (d.x.values > x_lo) & (d.x.values < x_hi) & (d.inflow_fraction.values < 0.5)
    p0, rs0, rg0, up = 1.0e5, m.solid.rho, m.gas.rho, float(cfg.boundary.left.velocity)
    P1 = float(np.median(d.p.values[sel]))
    Y_s = 0.8 * rs0 / (0.8 * rs0 + 0.2 * rg0)
    rev = (Y_s * (isentrope_energy(P1, rs0, p0, m.solid.gamma, m.solid.p_inf)
                  - isentrope_energy(p0, rs0, p0, m.solid.gamma, m.solid.p_inf))
           + (1 - Y_s) * (isentrope_energy(P1, rg0, p0, m.gas.gamma, m.gas.p_inf)
                          - isentrope_energy(p0, rg0, p0, m.gas.gamma, m.gas.p_inf)))
    closed = up ** 2 * (P1 + p0) / (2 * (P1 - p0)) - rev
    a, rho = d.alpha_s.values, d.rho.values
    irr_s = d.solid_internal_energy.values - a * d.rho_s.values * isentrope_energy(
        d.p_s.values, rs0, p0, m.solid.gamma, m.solid.p_inf)
    irr_g = d.gas_internal_energy.values - (1 - a) * d.rho_g.values * isentrope_energy(
        d.p_g.values, rg0, p0, m.gas.gamma, m.gas.p_inf)
    audit = ((irr_s + irr_g + d.hotspot_energy.values) / rho)[sel].mean()
    return audit, closed


def test_dissipation_behind_the_front_matches_the_jump_conditions(piston):
    cfg, ds = piston
    audit, closed = _plateau_dissipation(cfg, ds)
    assert 1500 < closed < 1800  # J/kg at 60 m/s
    assert audit == pytest.approx(closed, rel=0.02)


def test_the_paper_source_is_not_paid_for():
    """The same checks on the configuration-energy source: the reservoir is extra energy."""
    cfg = _consistent(**{"hotspot.source": "configuration"})
    ds = deterministic_dataset(cfg)
    audit, closed = _plateau_dissipation(cfg, ds)
    assert audit > 2.0 * closed
    assert np.abs(ds.energy_balance_residual.values).max() > 1e-3


def test_closed_box_balance_closes_to_round_off():
    """Walls at both ends, a compacting pressure step: nothing crosses the boundary, flow plus reservoir is
    constant to round-off while the reservoir fills."""
    sets = {"boundary.left.type": "wall", "boundary.left.velocity": "null", "initial.type": "riemann",
            "initial.x0": 0.008, "initial.left": "{alpha_s: 0.8, rho_s: 1903.0, rho_g: 60.0, u: 0.0, p: 5.0e6}",
            "initial.right": "{alpha_s: 0.8, rho_s: 1903.0, rho_g: 1.1606, u: 0.0, p: 1.0e5}"}
    cfg = _consistent(cells=100, t_end=10.0e-6, **sets)
    ds = deterministic_dataset(cfg)
    assert float(ds.hotspot_reservoir[-1]) > 0
    assert np.abs(ds.boundary_energy_inflow.values).max() == 0.0
    assert np.abs(ds.energy_balance_residual.values).max() < 1e-10


def test_dissipation_route_needs_f2_and_the_audit():
    with pytest.raises(ConfigError, match="hotspot.source"):
        _consistent(**{"model.flow": "kapila"})
    with pytest.raises(ConfigError, match="output.energy_audit"):
        _consistent(**{"output.energy_audit": "false"})
