"""Config -> solver inputs: the flat solver parameters, the initial state, the output times and the
quantities derived from the config that runs and products share (pore number density, initial relaxation
time, energy budget).  Reason to change: the mapping of the config contract onto the solver (design.md 3).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from solver import state as S
from solver.initial import conserved_state
from solver.params import Params

from ..config import ConfigError

#: saved field name -> the solver's frame code (solver/state.py FIELD_NAMES)
FIELD_CODE = {name: code for code, name in enumerate(S.FIELD_NAMES)}
IMPLEMENTED_FLOWS = ("kapila", "finite_rate")


def solver_params(cfg) -> Params:
    """Flat solver parameters from a Config."""
    if cfg.model.flow not in IMPLEMENTED_FLOWS:
        raise ConfigError(f"model.flow: {cfg.model.flow!r} is not implemented yet (available: "
                          f"{', '.join(IMPLEMENTED_FLOWS)}); F1 is planned (physics.md 1.2)")
    m = cfg.materials
    ce = cfg.configuration_energy
    ref_p, ref_rho = reference_state(cfg)
    return Params(
        g1=m.solid.gamma, pi1=m.solid.p_inf, cv1=m.solid.cv, g2=m.gas.gamma, pi2=m.gas.p_inf, cv2=m.gas.cv,
        dx=cfg.dx, cfl=cfg.model.cfl, order=cfg.model.order, limiter=S.LIMITER_CODES[cfg.model.limiter],
        star=S.STAR_CODES[cfg.model.star_state],
        bc_left=S.BOUNDARY_CODES[cfg.boundary.left.type], v_left=float(cfg.boundary.left.velocity or 0.0),
        bc_right=S.BOUNDARY_CODES[cfg.boundary.right.type], v_right=float(cfg.boundary.right.velocity or 0.0),
        hotspot=1, A_B=ce.A, m_B=ce.m, n_B=ce.n, a0_B=ce.alpha_s0,
        conductivity=cfg.hotspot.conductivity, n_prof=float(cfg.hotspot.profile_exponent),
        p_ref=ref_p, rho_s_ref=ref_rho, Z=cfg.reaction.Z, T_act=cfg.reaction.T_activation,
        prefactor=S.PREFACTOR_CODES[cfg.reaction.prefactor],
        flow=S.FLOW_CODES[cfg.model.flow], mu_acc=float(cfg.model.mu_acc),
        inv_tau=(1.0 / cfg.model.tau) if cfg.model.tau else 0.0,
        source=S.SOURCE_CODES[cfg.hotspot.source], f_diss=float(cfg.hotspot.dissipation_fraction),
        shell=S.HOTSPOT_MODELS[cfg.hotspot.model], shell_nodes=int(cfg.hotspot.shell.nodes),
        shell_stretch=float(cfg.hotspot.shell.stretch),
        heat=float(cfg.reaction.heat) if cfg.hotspot.model == "shell" else 0.0,  # released in the shell only
        material=int(cfg.analysis.material_frame),
        rest_tol=float(cfg.model.rest_tolerance),
    )


class BedState(NamedTuple):
    """The state of the undisturbed bed (SI units)."""

    alpha_s: float  # solid volume fraction, 1
    p: float  # pressure, Pa
    rho_s: float  # solid material density, kg m-3
    rho_g: float  # gas density, kg m-3
    u: float  # velocity, m s-1


def undisturbed_bed(cfg) -> BedState:
    """The undisturbed bed ahead of the compaction front: the right state of a Riemann problem, else the
    uniform initial state, its alpha_s the mean of the porosity block if there is one and its phase
    densities ``materials.<phase>.rho`` where ``initial`` gives none.  The pre-shock state of the
    core-temperature Hugoniot (physics.md 5.3), of the initial relaxation time (1.3), of the pore number
    density (5.1) and of the cost model's sound speed."""
    ini = cfg.initial
    if ini.type == "riemann":
        r = ini.right
        return BedState(r.alpha_s, r.p, r.rho_s, r.rho_g, r.u)
    m = cfg.materials
    return BedState(cfg.porosity.mean if cfg.porosity is not None else ini.alpha_s, ini.p,
                    ini.rho_s if ini.rho_s is not None else m.solid.rho,
                    ini.rho_g if ini.rho_g is not None else m.gas.rho, ini.u)


def reference_state(cfg):
    """Pre-shock (p0, rho_s0) of the core-temperature Hugoniot (physics.md 5.3): the undisturbed bed."""
    bed = undisturbed_bed(cfg)
    return bed.p, bed.rho_s


def cell_centres(cfg) -> np.ndarray:
    return (np.arange(cfg.grid.cells) + 0.5) * cfg.dx


def output_times(cfg) -> np.ndarray:
    """0, dt_out, 2 dt_out, ... and t_end exactly (the last interval may be shorter): the saved frames
    (physics.md 4.4.1), s."""
    t_end, dt = cfg.time.t_end, cfg.time.output_interval
    n = max(1, math.ceil(t_end / dt - 1e-9))
    return np.minimum(np.arange(n + 1) * dt, t_end)


def probe_frame(cfg, t=None) -> int:
    """Index of the probe frame: the saved frame at or just below ``analysis.probe.t`` (physics.md 6.4),
    in the output times ``t`` (s; default :func:`output_times`).  A relative tolerance of 1e-9 keeps a probe
    time that is a multiple of the output interval on its own frame, which the rounding of ``k dt_out``
    may put a few ulp above it."""
    t = output_times(cfg) if t is None else np.asarray(t)
    return int(np.searchsorted(t, cfg.analysis.probe.t * (1 + 1e-9), side="right") - 1)


def mean_porosity(cfg) -> float:
    """alpha_g of the mean bed, which fixes the pore number density N_g (physics.md 5.1)."""
    return 1.0 - undisturbed_bed(cfg).alpha_s


def pore_number_density(cfg) -> float:
    """N_g = alpha_g_mean / ((4/3) pi R_g0^3), uniform in the initial bed (physics.md 5.1); R_g0 is
    hotspot.pore_radius, or one pore per grain (:attr:`pipeline.config.Config.resolved_pore_radius`)."""
    return mean_porosity(cfg) / (4.0 / 3.0 * math.pi * cfg.resolved_pore_radius ** 3)


def initial_state(cfg, prm: Params, alpha_s=None) -> np.ndarray:
    """Conserved initial state (NVAR, nx + 2 NG, R).  ``alpha_s``: optional (nx, R) random field."""
    nx = cfg.grid.cells
    ini = cfg.initial
    n_pores = pore_number_density(cfg)
    if ini.type == "riemann":
        x = cell_centres(cfg)[:, None]
        left = x < ini.x0

        def side(name):
            return np.where(left, getattr(ini.left, name), getattr(ini.right, name))

        return conserved_state(side("alpha_s"), side("rho_s"), side("rho_g"), side("u"), side("p"),
                               n_pores, prm)
    bed = undisturbed_bed(cfg)
    if alpha_s is None:
        alpha_s = np.full((nx, 1), ini.alpha_s)
    return conserved_state(alpha_s, bed.rho_s, bed.rho_g, bed.u, bed.p, n_pores, prm)


def initial_relaxation_time(cfg) -> float:
    """tau = 1/(mu (rho_s c_s^2/alpha_s + rho_g c_g^2/alpha_g)) of the undisturbed bed (s) under F2's law
    (physics.md 1.3), or the configured model.compaction.tau."""
    if cfg.model.tau:
        return float(cfg.model.tau)
    m = cfg.materials
    a, p, rs, rg, _ = undisturbed_bed(cfg)
    n_pores = pore_number_density(cfg)
    ag = 1.0 - a
    s_i = (4.0 * math.pi * n_pores) ** (1.0 / 3.0) * (3.0 * ag) ** (2.0 / 3.0)
    c1, c2 = m.solid.gamma * (p + m.solid.p_inf), m.gas.gamma * (p + m.gas.p_inf)
    mu = cfg.model.mu_acc * s_i / (math.sqrt(c1 * rs) + math.sqrt(c2 * rg))
    k = mu * (c1 / a + c2 / ag)
    return 1.0 / k if k > 0 else math.inf


def energy_budget(cfg) -> float:
    """Internal energy per unit mass that the shock delivers, u_p^2/2 (physics.md 11), or the configured value;
    0 where the config defines none (``auto`` without a left piston).  Computed once, by
    :attr:`pipeline.config.Config.resolved_energy_budget`."""
    return cfg.resolved_energy_budget or 0.0
