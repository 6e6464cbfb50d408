"""Quantities carried with the solid: the pore shells' node excesses and the material-frame accumulators
(docs/hotspot_shell.md 8, physics.md 6.8).

A quantity phi per unit solid mass (K for a shell node, s for a residence time, ...) is carried with the
solid by the conservation law d(alpha_s rho_s phi)/dt + d(alpha_s rho_s u_s phi)/dx = alpha_s rho_s S, the
law alpha_s rho_s E_hs obeys.  It is transported here after the flow's step, operator split, with the solid
mass fluxes of that step: the stage-weighted face fluxes of alpha_s rho_s (``add_mass_flux``), so that the
solid mass the transport moves is the mass the flow moved, a uniform phi stays uniform and the total of
alpha_s rho_s phi changes only by what crosses the boundary faces.  Donor cell (first order in x): each face
carries the value of its upwind cell, which keeps every phi between its neighbours' values (a convex
combination under the flow's CFL limit), positive and bounded.  Material entering through a boundary face
(the piston's injected material, or an inflow at a transmissive boundary) carries phi = 0: it has no history
in the bed.  The sources (the shell's heating, the accumulators' increments) are added by the hot-spot pass.
"""
from numba import njit

from .flags import INLINE, KERNEL


@njit(**INLINE)
def add_mass_flux(mflux, F_ars, weight, first):
    """mflux[f, r] (kg m-2 s-1) = weight F_ars[f, r] (``first``: the step's first stage) or += it: the
    stage-weighted solid mass flux of the step through every face."""
    for f in range(mflux.shape[0]):
        for r in range(mflux.shape[1]):
            mflux[f, r] = weight * F_ars[f, r] if first else mflux[f, r] + weight * F_ars[f, r]


@njit(**KERNEL)
def transport(phi, ars_old, mflux, dt, mask, inv_dx, ng, carry, outflow, out_weight):
    """Donor-cell transport of the rows phi[k, j, r] (per unit solid mass; interior cells only) over the step
    dt[r] of every lane whose ``mask`` is True, with the step's face mass fluxes mflux[f, r] (f = 0..nx) and
    alpha_s rho_s at the start of the step ``ars_old`` (with ``ng`` ghost cells on each side):

        (alpha_s rho_s phi)_j' = ars_old_j phi_j - dt/dx (m_{j+1/2} phi_up - m_{j-1/2} phi_up),
        phi_j' = that / (ars_old_j - dt/dx (m_{j+1/2} - m_{j-1/2})),

    phi_up the value of the face's upwind cell, 0 for material entering through a boundary face.  The
    denominator is the solid mass the same fluxes leave in the cell, so a uniform phi stays uniform.
    ``outflow[r]`` += sum_k out_weight[k] dt (m phi) through the two boundary faces (positive out), the
    weighted content (per unit area) the step carries out of the domain.  ``carry`` (nl,) is scratch.
    """
    nk, nx, nl = phi.shape
    for k in range(nk):
        wk = out_weight[k]
        p = phi[k]
        # flux through the left boundary face: out (m < 0) with the first cell's value, in with 0
        for r in range(nl):
            m = mflux[0, r]
            g = m * p[0, r] if m < 0.0 else 0.0
            carry[r] = g
            outflow[r] = outflow[r] - wk * dt[r] * g if mask[r] else outflow[r]
        for j in range(nx):
            last = j == nx - 1
            for r in range(nl):
                m = mflux[j + 1, r]
                own = p[j, r]
                nb = 0.0 if last else p[j + 1, r]
                g_r = m * (own if m > 0.0 else nb)
                a0 = ars_old[j + ng, r]
                h = dt[r] * inv_dx
                a1 = a0 - h * (m - mflux[j, r])
                v = (a0 * own - h * (g_r - carry[r])) / a1
                p[j, r] = v if mask[r] else own
                carry[r] = g_r
        for r in range(nl):
            outflow[r] = outflow[r] + wk * dt[r] * carry[r] if mask[r] else outflow[r]


__all__ = ["add_mass_flux", "transport"]
