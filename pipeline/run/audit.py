"""The energy audit of a run (docs/energy.md): where every joule of the flow and of the hot-spot reservoir is,
at every saved frame, from the saved fields and the time-integrated boundary fluxes.

Per unit cross-section (J m-2), per realization and frame:

- kinetic K = sum rho u^2/2 dx, internal energies I_s = sum alpha_s rho_s e_s dx and I_g, the reservoir
  H = sum alpha_s rho_s E_hs dx, the flow's total E = sum rho E dx;
- the irreversible energy of each phase, D_k = sum alpha_k rho_k [e_k - e_k^s(p_k)] dx: the internal energy
  above the phase's isentrope through the undisturbed bed (p0, rho_k0) at its own pressure, a state function
  that is >= 0 exactly where the phase's entropy rose; the dissipated energy D = D_s + D_g + H (the reservoir
  holds heat that the flow dissipated, when the source is paid for);
- the energy that crossed the boundaries, int (F_E + F_Ehs) dt at both faces, and its share the piston did as
  work, v_p int P_face dt with P_face = F_mom - v_p F_mass at a moving face (the rest is the energy the
  injected material carried in, physics.md 4.5);
- the balance residual (E + H)(t) - (E + H)(0) - inflow(t), relative to the energy delivered.

Pure numpy on arrays; the solver's own dissipation counters are not used.  Reason to change: the audit's
definitions.
"""
from __future__ import annotations

import numpy as np

from solver import state as S

#: the audit's per-frame variables: name -> (units, long name)
AUDIT_META = {
    "kinetic_energy": ("J m-2", "kinetic energy in the domain per unit cross-section"),
    "solid_internal_energy_total": ("J m-2", "solid internal energy in the domain per unit cross-section"),
    "gas_internal_energy_total": ("J m-2", "gas internal energy in the domain per unit cross-section"),
    "hotspot_reservoir": ("J m-2", "hot-spot heat (alpha_s rho_s E_hs) in the domain per unit cross-section"),
    "solid_irreversible_energy": ("J m-2", "solid internal energy above its isentrope through the undisturbed "
                                           "state at its own pressure, in the domain"),
    "gas_irreversible_energy": ("J m-2", "gas internal energy above its isentrope through the undisturbed state at "
                                         "its own pressure, in the domain"),
    "dissipated_energy": ("J m-2", "irreversible energy of both phases plus the hot-spot reservoir, in the domain"),
    "boundary_energy_inflow": ("J m-2", "time integral of the total-energy and reservoir fluxes into the domain "
                                        "through both boundary faces"),
    "piston_work": ("J m-2", "work of the boundary stress on moving faces: v_face times the time integral of the "
                             "face stress (F_mom - v_face F_mass)"),
    "energy_balance_residual": ("1", "(E + H)(t) - (E + H)(0) - boundary_energy_inflow(t), relative to the largest "
                                     "|boundary_energy_inflow| of the run (to |E + H|(0) on a closed box)"),
}


def isentrope_energy(p, rho0, p0, gamma, p_inf):
    """Specific internal energy (J/kg) on the stiffened-gas isentrope through (p0, rho0) at pressure p:
    rho^s = rho0 ((p + pi)/(p0 + pi))^(1/gamma), e^s = (p + gamma pi)/((gamma - 1) rho^s)."""
    rho_s = rho0 * ((p + p_inf) / (p0 + p_inf)) ** (1.0 / gamma)
    return (p + gamma * p_inf) / ((gamma - 1.0) * rho_s)


def reference_densities(cfg):
    """(p0, rho_s0, rho_g0) of the undisturbed bed: the isentropes' common origin."""
    from .parameters import reference_state

    p0, rho_s0 = reference_state(cfg)
    ini = cfg.initial
    if ini.type == "riemann":
        rho_g0 = ini.right.rho_g
    else:
        rho_g0 = ini.rho_g if ini.rho_g is not None else cfg.materials.gas.rho
    return p0, rho_s0, rho_g0


def _face_work(bflux_frames, side, v_face):
    """v_face int P_face dt at one face from the time-integrated mass and momentum fluxes (F_mom = m u* + P at a
    face whose contact speed is imposed, u* = v_face)."""
    k_mass = (S.TRACKED.index(S.ARS), S.TRACKED.index(S.ARG))
    k_mom = S.TRACKED.index(S.MOM)
    mass = bflux_frames[k_mass[0], side] + bflux_frames[k_mass[1], side]
    return v_face * (bflux_frames[k_mom, side] - v_face * mass)


def energy_audit(cfg, fields, bflux_frames, dx):
    """The audit's variables of a batch, each (realization, t).

    Parameters
    ----------
    cfg : Config (materials, boundary, initial state).
    fields : mapping name -> array (realization, x, t) of at least config.AUDIT_FIELDS, float64.
    bflux_frames : array (len(TRACKED), 2, t, realization): the time-integrated boundary fluxes of the tracked
        components at the left (0) and right (1) face at every frame (solver.integrate).
    dx : cell size (m).
    """
    m = cfg.materials
    p0, rho_s0, rho_g0 = reference_densities(cfg)
    a = fields["alpha_s"]
    rho_s, rho_g = fields["rho_s"], fields["rho_g"]
    p_s, p_g = fields["p_s"], fields["p_g"]
    I_s, I_g = fields["solid_internal_energy"], fields["gas_internal_energy"]
    total = lambda f: f.sum(axis=1) * dx  # noqa: E731 (realization, x, t) -> (realization, t)
    irr_s = I_s - a * rho_s * isentrope_energy(p_s, rho_s0, p0, m.solid.gamma, m.solid.p_inf)
    irr_g = I_g - (1.0 - a) * rho_g * isentrope_energy(p_g, rho_g0, p0, m.gas.gamma, m.gas.p_inf)
    H = total(fields["hotspot_energy"])
    E = total(fields["total_energy"])
    bf = np.transpose(bflux_frames, (0, 1, 3, 2))  # (q, side, realization, t)
    k_e, k_h = S.TRACKED.index(S.ENE), S.TRACKED.index(S.EHS)
    inflow = (bf[k_e, 0] + bf[k_h, 0]) - (bf[k_e, 1] + bf[k_h, 1])
    work = np.zeros_like(inflow)
    for side, bc, sign in ((0, cfg.boundary.left, 1.0), (1, cfg.boundary.right, -1.0)):
        if bc.type == "piston":
            work += sign * _face_work(bf, side, float(bc.velocity))
        elif bc.type == "transmissive":
            work += np.nan  # the face velocity is not imposed: no work split
    content = E + H
    scale = np.nanmax(np.abs(inflow), axis=1, keepdims=True)
    scale = np.where(scale > 0, scale, np.abs(content[:, :1]))
    residual = (content - content[:, :1] - inflow) / scale
    D_s, D_g = total(irr_s), total(irr_g)
    return {
        "kinetic_energy": total(0.5 * fields["rho"] * fields["u"] ** 2),
        "solid_internal_energy_total": total(I_s),
        "gas_internal_energy_total": total(I_g),
        "hotspot_reservoir": H,
        "solid_irreversible_energy": D_s,
        "gas_irreversible_energy": D_g,
        "dissipated_energy": D_s + D_g + H,
        "boundary_energy_inflow": inflow,
        "piston_work": work,
        "energy_balance_residual": residual,
    }


def audit_variables(cfg, fields, bflux_frames, dx, dims=("realization", "t")):
    """The audit as labelled variables (dims, values, attrs) for a run's dataset."""
    values = energy_audit(cfg, fields, bflux_frames, dx)
    out = {}
    for name, v in values.items():
        units, long = AUDIT_META[name]
        out[name] = (dims, v, {"units": units, "long_name": long, "comment": "energy audit, docs/energy.md"})
    return out
