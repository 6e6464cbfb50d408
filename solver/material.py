"""Quantities carried with the solid: the pore shells' node excesses and the material-frame accumulators
(docs/hotspot_shell.md 8, physics.md 6.8).

A quantity phi per unit solid mass (K for a shell node, s for a residence time, ...) is carried with the
solid by the conservation law d(alpha_s rho_s phi)/dt + d(alpha_s rho_s u_s phi)/dx = alpha_s rho_s S, the
law alpha_s rho_s E_hs obeys.  It is transported here after the flow's step, operator split, with the solid
mass fluxes of that step: the stage-weighted face fluxes of alpha_s rho_s (``add_mass_flux``), so that the
solid mass the transport moves is the mass the flow moved, a uniform phi stays uniform and the total of
alpha_s rho_s phi changes only by what crosses the boundary faces.  The face values are upwind MUSCL-Hancock
with the minmod limiter (second order where phi is smooth, no new extrema at its jumps), so a hot shell is
not smeared over its neighbours as a donor cell would smear it.  Material entering through a boundary face
(the piston's injected material, or an inflow at a transmissive boundary) carries phi = 0: it has no history
in the bed.  The sources (the shell's heating, the accumulators' increments) are added by the hot-spot pass.
"""
from numba import njit

from .flags import INLINE, KERNEL
from .state import NG


@njit(**INLINE)
def add_mass_flux(mflux, F_ars, weight, first):
    """mflux[f, r] (kg m-2 s-1) = weight F_ars[f, r] (``first``: the step's first stage) or += it: the
    stage-weighted solid mass flux of the step through every face."""
    for f in range(mflux.shape[0]):
        for r in range(mflux.shape[1]):
            mflux[f, r] = weight * F_ars[f, r] if first else mflux[f, r] + weight * F_ars[f, r]


@njit(**INLINE)
def _minmod(a, b):
    """The minmod of two differences: the one of smaller magnitude if they have one sign, else 0."""
    m = a if abs(a) < abs(b) else b
    return m if a * b > 0.0 else 0.0


@njit(**KERNEL)
def transport(phi, ars_old, mflux, dt, mask, inv_dx, face, outflow, out_weight):
    """Transport of the rows phi[k, j, r] (per unit solid mass; interior cells only) over the step dt[r] of every
    lane whose ``mask`` is True, with the step's face mass fluxes mflux[f, r] (f = 0..nx) and alpha_s rho_s at the
    start of the step ``ars_old`` (with state.NG ghost cells on each side):

        (alpha_s rho_s phi)_j' = ars_old_j phi_j - dt/dx (m_{j+1/2} phi_{j+1/2} - m_{j-1/2} phi_{j-1/2}),
        phi_j' = that / (ars_old_j - dt/dx (m_{j+1/2} - m_{j-1/2})).

    The face value phi_{j+1/2} is the upwind cell's MUSCL-Hancock value for advection, phi_u +- (1 - c)/2 s_u
    with the minmod slope s_u of the upwind cell and its Courant number c = |m| dt/(alpha_s rho_s dx): second
    order where phi is smooth, no new extrema at jumps (the face value lies between the upwind cell's value and
    its neighbours'). The boundary cells have no slope; a boundary face carries the first cell's value out and 0
    in (material entering the domain has no history).  The denominator is the solid mass the same fluxes leave
    in the cell, so a uniform phi stays uniform, and the sum of alpha_s rho_s phi dx changes only by what the two
    boundary faces carry: ``outflow[r]`` += sum_k out_weight[k] dt (m phi) through them (positive out).
    ``face`` (nx + 1, nl) is scratch (the face fluxes of one row).
    """
    nk, nx, nl = phi.shape
    for k in range(nk):
        wk = out_weight[k]
        p = phi[k]
        # the face fluxes from the old values
        for r in range(nl):
            m = mflux[0, r]
            face[0, r] = m * p[0, r] if m < 0.0 else 0.0
            m = mflux[nx, r]
            face[nx, r] = m * p[nx - 1, r] if m > 0.0 else 0.0
        for f in range(1, nx):
            for r in range(nl):
                m = mflux[f, r]
                h = dt[r] * inv_dx
                # the left cell f - 1 upwind (m > 0) or the right cell f (m < 0); no slope in a boundary cell
                pl = p[f - 1, r]
                pr = p[f, r]
                sl = _minmod(pl - p[f - 2, r], pr - pl) if f >= 2 else 0.0
                sr = _minmod(pr - pl, p[f + 1, r] - pr) if f <= nx - 2 else 0.0
                cl = m * h / ars_old[f - 1 + NG, r]
                cr = -m * h / ars_old[f + NG, r]
                v = pl + 0.5 * (1.0 - cl) * sl if m > 0.0 else pr - 0.5 * (1.0 - cr) * sr
                face[f, r] = m * v
        for r in range(nl):
            out = dt[r] * (face[nx, r] - face[0, r])
            outflow[r] = outflow[r] + wk * out if mask[r] else outflow[r]
        for j in range(nx):
            for r in range(nl):
                own = p[j, r]
                a0 = ars_old[j + NG, r]
                h = dt[r] * inv_dx
                a1 = a0 - h * (mflux[j + 1, r] - mflux[j, r])
                v = (a0 * own - h * (face[j + 1, r] - face[j, r])) / a1
                p[j, r] = v if mask[r] else own


__all__ = ["add_mass_flux", "transport"]
