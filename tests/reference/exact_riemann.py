"""Exact Riemann solver for the 1-D Euler equations with stiffened-gas EOS.

Independent reference implementation (pure numpy/scipy) used by the test-suite
to verify the numerical flow solver.  It must not import anything from
``solver/`` or ``pipeline/``.

Equation of state (physics.md Sec. 2, q = 0)::

    p = (g - 1) rho e - g p_inf,        c^2 = g (p + p_inf) / rho.

The left and right states may be *different* materials (different ``gamma``
and ``p_inf``); the contact separates them.

Method
------
Toro's exact solver (E. F. Toro, *Riemann Solvers and Numerical Methods for
Fluid Dynamics*, 3rd ed., Springer 2009, Ch. 4, eqs. 4.5-4.9 and 4.52-4.64)
generalised to the stiffened gas: on each side K every formula of the ideal
gas is applied to the shifted pressure ``pbar = p + p_inf_K``.  This is exact
within one material: with ``E = rho e + rho u^2/2 = pbar/(g-1) + p_inf +
rho u^2/2`` and ``E + p = g pbar/(g-1) + rho u^2/2``, the Euler equations in
``(rho, u, pbar)`` are those of an ideal gas (the constant ``p_inf`` in ``E``
drops out of ``d_t E``; ``d_x p = d_x pbar``).  Across the contact it is
``p`` (not ``pbar``) that is continuous, so p* is solved for in one common
variable and each side applies its own shift.  Concretely, with ``pbar_K = p_K +
p_inf_K`` and ``pbar* = p* + p_inf_K``:

* shock (p* > p_K), Toro eq. 4.6 / 4.7::

      f_K(p) = (p - p_K) sqrt(A_K / (p + p_inf_K + B_K)),
      A_K = 2 / ((g_K + 1) rho_K),   B_K = (g_K - 1)/(g_K + 1) pbar_K

* rarefaction (p* <= p_K), Toro eq. 4.6 / 4.7::

      f_K(p) = 2 c_K/(g_K - 1) [ ((p + p_inf_K)/pbar_K)^((g_K - 1)/(2 g_K)) - 1 ]

and p* is the root of ``f(p) = f_L(p) + f_R(p) + u_R - u_L`` (Toro eq. 4.5),
u* = (u_L + u_R)/2 + (f_R(p*) - f_L(p*))/2 (Toro eq. 4.9).

``f`` is monotonically increasing on ``p > -min(p_inf_L, p_inf_R)`` (both
shifted pressures positive).  The root is found by
:func:`scipy.optimize.brentq` on a safe bracket inside that range, in the
variable ``p`` or, when p* is close to the cavitation limit, in
``p + min(p_inf_L, p_inf_R)``, so that the relevant digits are resolved in
both regimes.  If ``f(-min(p_inf)) >= 0`` the exact solution would require a
pressure at or below the limit of the EOS (vacuum / cavitation); this solver
then raises :class:`ValueError`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = ["SGState", "star_state", "sample", "sound_speed"]


@dataclass(frozen=True)
class SGState:
    """Uniform state of a stiffened gas.

    Parameters
    ----------
    rho : float
        Density (kg/m^3), > 0.
    u : float
        Velocity (m/s).
    p : float
        Pressure (Pa), with ``p + p_inf > 0``.
    gamma : float, optional
        Ratio ``g`` of the stiffened-gas EOS (default 1.4), > 1.
    p_inf : float, optional
        Stiffening pressure ``p_inf`` (Pa, default 0).
    """

    rho: float
    u: float
    p: float
    gamma: float = 1.4
    p_inf: float = 0.0

    def __post_init__(self):
        if not self.rho > 0.0:
            raise ValueError(f"density must be positive, got {self.rho}")
        if not self.gamma > 1.0:
            raise ValueError(f"gamma must be > 1, got {self.gamma}")
        if not self.p + self.p_inf > 0.0:
            raise ValueError(f"p + p_inf must be positive, got {self.p + self.p_inf}")

    @property
    def c(self) -> float:
        """Sound speed ``sqrt(g (p + p_inf) / rho)`` (physics.md Sec. 2)."""
        return sound_speed(self.rho, self.p, self.gamma, self.p_inf)


def sound_speed(rho, p, gamma, p_inf=0.0):
    """Stiffened-gas sound speed ``c = sqrt(g (p + p_inf) / rho)`` (physics.md Sec. 2).

    Parameters
    ----------
    rho, p : float or ndarray
        Density and pressure.
    gamma, p_inf : float
        EOS parameters.

    Returns
    -------
    float or ndarray
        Sound speed.
    """
    return np.sqrt(gamma * (np.asarray(p) + p_inf) / np.asarray(rho))


def _f_side(y, s: SGState, off: float) -> float:
    """Toro's pressure function f_K (eq. 4.6/4.7) for a stiffened gas.

    The unknown is ``y = p + off``; ``off`` is either 0 or
    ``min(p_inf_L, p_inf_R)`` (see :func:`_solve_star`), chosen so that ``y``
    carries the significant digits of the star pressure.

    Parameters
    ----------
    y : float
        Trial star pressure plus ``off``.
    s : SGState
        Side state K.
    off : float
        Offset of the unknown.

    Returns
    -------
    float
        ``f_K(p)`` with ``p = y - off``.
    """
    g = s.gamma
    pb = y + (s.p_inf - off)     # p + p_inf_K  (>= 0 on the admissible range)
    pbk = s.p + s.p_inf          # p_K + p_inf_K
    dp = y - (s.p + off)         # p - p_K
    if dp > 0.0:  # shock
        a = 2.0 / ((g + 1.0) * s.rho)
        b = (g - 1.0) / (g + 1.0) * pbk
        f = dp * np.sqrt(a / (pb + b))
    else:  # rarefaction
        c = s.c
        ex = (g - 1.0) / (2.0 * g)
        # r**ex - 1 with r = pb/pbk.  For r ~ 1 use expm1/log1p of (p - p_K)/pbk
        # (no cancellation when p_inf >> |p - p_K|, e.g. weak waves in water or
        # HMX); for r far from 1 (deep rarefactions, r -> 0) use r**ex directly,
        # since 1 + (p - p_K)/pbk would itself lose the digits of r.
        x = dp / pbk
        if abs(x) < 0.5:
            f = 2.0 * c / (g - 1.0) * np.expm1(ex * np.log1p(x))
        else:
            f = 2.0 * c / (g - 1.0) * (max(pb / pbk, 0.0) ** ex - 1.0)
    return float(f)


def _pressure_function(y, left: SGState, right: SGState, off: float) -> float:
    """``f(p) = f_L(p) + f_R(p) + u_R - u_L`` (Toro eq. 4.5), as a function of ``y = p + off``."""
    return _f_side(y, left, off) + _f_side(y, right, off) + (right.u - left.u)


def _solve_star(left: SGState, right: SGState) -> tuple[float, float]:
    """Root of Toro's pressure function on a safe bracket.

    Let ``shift = min(p_inf_L, p_inf_R)``; the admissible range is
    ``p > -shift``.  The unknown is ``y = p + off`` with

    * ``off = shift`` if ``p* < -shift/2`` (near cavitation; detected by the
      sign of ``f(-shift/2)``), bracket ``y in (0, shift/2)``: ``p* + p_inf``
      is then resolved in relative terms;
    * ``off = 0`` otherwise, bracket ``y in [-shift/2, y_hi)``, ``y_hi`` grown
      until ``f > 0``: ``p*`` itself is resolved in relative terms (matters
      when ``|p*| << p_inf``).

    :func:`scipy.optimize.brentq` converges to a relative tolerance of
    4 machine epsilons in ``y``.

    Returns
    -------
    (float, float)
        ``y*`` and ``off`` (``p* = y* - off``).

    Raises
    ------
    ValueError
        If ``f(p = -shift) >= 0`` (the solution would need p* at or below the
        EOS limit of the softer material: vacuum / cavitation, not represented).
    """
    shift = min(left.p_inf, right.p_inf)
    f_min = _pressure_function(0.0, left, right, shift)
    if f_min >= 0.0:
        raise ValueError(
            "exact solution requires p* <= -min(p_inf) (vacuum/cavitation); "
            f"f(p_min)={f_min:g} >= 0"
        )
    if shift > 0.0 and _pressure_function(0.5 * shift, left, right, shift) > 0.0:
        off, y_lo, y_hi = shift, 0.0, 0.5 * shift
    else:
        off, y_lo = 0.0, -0.5 * shift
        y_hi = max(left.p, right.p, y_lo)
        for _ in range(2100):
            if _pressure_function(y_hi, left, right, off) > 0.0:
                break
            # double the distance from the admissible limit p = -shift
            y_hi = -shift + 2.0 * (y_hi + shift) if y_hi + shift > 0.0 else 1.0
        else:  # pragma: no cover - physically impossible for finite data
            raise RuntimeError("could not bracket p*")
    y_try = min(left.p, right.p) + off
    if y_lo < y_try < y_hi and _pressure_function(y_try, left, right, off) < 0.0:
        y_lo = y_try
    if _pressure_function(y_lo, left, right, off) == 0.0:
        return float(y_lo), float(off)
    # xtol is negligible; the relative tolerance 4 eps controls convergence
    y = brentq(_pressure_function, y_lo, y_hi, args=(left, right, off),
               xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=5000)
    return float(y), float(off)


def star_state(left: SGState, right: SGState) -> dict:
    """Exact star region and wave pattern of the stiffened-gas Riemann problem.

    Parameters
    ----------
    left, right : SGState
        Initial states (each with its own ``gamma``, ``p_inf``).

    Returns
    -------
    dict
        ``p_star``, ``u_star`` : star pressure and velocity (Toro eqs. 4.5, 4.9);
        ``rho_star_left``, ``rho_star_right`` : star densities (Toro eqs. 4.50,
        4.53 for shocks, 4.54, 4.61 for rarefactions, in shifted pressure);
        ``left_wave``, ``right_wave`` : ``'shock'`` or ``'rarefaction'``;
        ``left_speeds``, ``right_speeds`` : ``(S,)`` for a shock (Toro eqs.
        4.52, 4.59), ``(S_head, S_tail)`` for a rarefaction (Toro eqs. 4.55,
        4.56, 4.62, 4.63);
        ``contact_speed`` : equal to ``u_star``;
        ``c_star_left``, ``c_star_right`` : star sound speeds;
        ``pbar_star_left``, ``pbar_star_right`` : ``p* + p_inf_K``, computed
        without the round-off of ``p*`` (useful close to cavitation, where
        ``p* + p_inf`` is small compared with ``|p*|``).
    """
    y_star, off = _solve_star(left, right)
    p_star = y_star - off
    fl = _f_side(y_star, left, off)
    fr = _f_side(y_star, right, off)
    u_star = 0.5 * (left.u + right.u) + 0.5 * (fr - fl)

    out = {"p_star": p_star, "u_star": u_star, "contact_speed": u_star}
    for name, s, sign in (("left", left, -1.0), ("right", right, +1.0)):
        g = s.gamma
        gr = (g - 1.0) / (g + 1.0)
        pbar_star = y_star + (s.p_inf - off)   # p* + p_inf_K, without round-off of p*
        ratio = pbar_star / (s.p + s.p_inf)
        c = s.c
        if y_star - (s.p + off) > 0.0:
            rho_s = s.rho * (ratio + gr) / (gr * ratio + 1.0)
            speed = s.u + sign * c * np.sqrt((g + 1.0) / (2.0 * g) * ratio + (g - 1.0) / (2.0 * g))
            out[f"{name}_wave"] = "shock"
            out[f"{name}_speeds"] = (float(speed),)
        else:
            rho_s = s.rho * ratio ** (1.0 / g)
            c_s = c * ratio ** ((g - 1.0) / (2.0 * g))
            out[f"{name}_wave"] = "rarefaction"
            out[f"{name}_speeds"] = (float(s.u + sign * c), float(u_star + sign * c_s))
        out[f"rho_star_{name}"] = float(rho_s)
        out[f"pbar_star_{name}"] = float(pbar_star)
        out[f"c_star_{name}"] = float(np.sqrt(g * pbar_star / rho_s)) if rho_s > 0 else 0.0
    out["u_star"] = float(u_star)
    out["contact_speed"] = float(u_star)
    return out


def sample(left: SGState, right: SGState, x, t, x0=0.0, *, return_side=False):
    """Sample the exact solution at positions ``x`` and time ``t``.

    Parameters
    ----------
    left, right : SGState
        Initial states, separated at ``x0``.
    x : array_like
        Positions.
    t : float
        Time (>= 0).  At ``t == 0`` the initial data are returned.
    x0 : float, optional
        Initial discontinuity position.
    return_side : bool, optional
        If True, also return an integer array: 0 where the material is the
        left one (x/t < contact speed), 1 where it is the right one.

    Returns
    -------
    rho, u, p : ndarray
        Exact density, velocity and pressure (Toro Sec. 4.5, fan states eqs.
        4.56 and 4.63 with ``p`` replaced by ``p + p_inf``).
    side : ndarray of int, optional
        Material indicator (only if ``return_side``).
    """
    x = np.asarray(x, dtype=float)
    if t < 0:
        raise ValueError("t must be >= 0")
    if t == 0:
        isl = x < x0
        rho = np.where(isl, left.rho, right.rho)
        u = np.where(isl, left.u, right.u)
        p = np.where(isl, left.p, right.p)
        side = np.where(isl, 0, 1)
        return (rho, u, p, side) if return_side else (rho, u, p)

    st = star_state(left, right)
    xi = (x - x0) / t
    ps, us = st["p_star"], st["u_star"]
    rho = np.empty_like(xi)
    u = np.empty_like(xi)
    p = np.empty_like(xi)
    is_left = xi < us

    for name, s, sign, mask_side in (("left", left, -1.0, is_left), ("right", right, +1.0, ~is_left)):
        g = s.gamma
        # sign * (xi - S) > 0: xi lies outside the wave, in the undisturbed state
        if st[f"{name}_wave"] == "shock":
            (S,) = st[f"{name}_speeds"]
            outside = (sign * (xi - S) > 0.0) & mask_side
            star = (~outside) & mask_side
            rho[outside], u[outside], p[outside] = s.rho, s.u, s.p
            rho[star], u[star], p[star] = st[f"rho_star_{name}"], us, ps
        else:
            sh, stl = st[f"{name}_speeds"]
            outside = (sign * (xi - sh) >= 0.0) & mask_side
            star = (sign * (xi - stl) <= 0.0) & mask_side & ~outside
            fan = mask_side & ~outside & ~star
            rho[outside], u[outside], p[outside] = s.rho, s.u, s.p
            rho[star], u[star], p[star] = st[f"rho_star_{name}"], us, ps
            if np.any(fan):
                c = s.c
                xf = xi[fan]
                # Toro eq. 4.56 (left, sign=-1) / 4.63 (right, sign=+1)
                base = 2.0 / (g + 1.0) - sign * (g - 1.0) / ((g + 1.0) * c) * (s.u - xf)
                rho[fan] = s.rho * base ** (2.0 / (g - 1.0))
                u[fan] = 2.0 / (g + 1.0) * (-sign * c + 0.5 * (g - 1.0) * s.u + xf)
                p[fan] = (s.p + s.p_inf) * base ** (2.0 * g / (g - 1.0)) - s.p_inf
    if return_side:
        return rho, u, p, np.where(is_left, 0, 1)
    return rho, u, p
