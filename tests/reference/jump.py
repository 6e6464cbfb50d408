"""Phase-Hugoniot jump for a piston-driven shock into a two-phase mixture.

Independent reference implementation (pure numpy/scipy) used by the
test-suite (physics.md Sec. 9.4-9.7).  It must not import anything from
``solver/`` or ``pipeline/``.

Model (physics.md Sec. 2 and 9.4)
---------------------------------
A uniform mixture of phases k at rest, in pressure equilibrium at ``p0``,
with volume fractions ``alpha_k0`` and densities ``rho_k0``, is hit by a
piston moving at ``u_p``.  Each phase is assumed to go from ``(p0, v_k0)`` to
``p`` along its *own* stiffened-gas Hugoniot, closed form (physics.md Sec. 2)::

    v_H,k(p) / v_k0 = [(g+1)(p0+pi) + (g-1)(p+pi)] / [(g+1)(p+pi) + (g-1)(p0+pi)]

(g = gamma_k, pi = p_inf_k).  Mass fractions ``Y_k = alpha_k0 rho_k0 / rho0``
are constant through the shock, so the mixture specific volume is
``v(p) = sum_k Y_k v_H,k(p)``.  The mixture Rankine-Hugoniot relations
(material at rest ahead, lab frame) give::

    u_p^2 = (p - p0)(v0 - v(p)),        sigma = u_p v0 / (v0 - v(p)).

The right-hand side of the first relation is strictly increasing in ``p`` for
``p > p0`` (both factors increase), so ``p1`` is found by
:func:`scipy.optimize.brentq` on a bracket ``(p0, p_hi)`` with ``p_hi`` grown
until the residual changes sign.

Because each phase obeys its own Hugoniot energy relation
``e_k1 - e_k0 = (p1 + p0)(v_k0 - v_k1)/2`` the mixture obeys
``e1 - e0 = (p1 + p0)(v0 - v1)/2 = u_p^2 (p1 + p0) / (2 (p1 - p0))``; this is
used as an independent check in the tests (with ``e_k`` evaluated from the
EOS, physics.md Sec. 2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "Phase",
    "hugoniot_volume_ratio",
    "piston_jump",
    "wood_speed",
    "frozen_speed",
    "phase_energy",
    "phase_temperature",
]


@dataclass(frozen=True)
class Phase:
    """One stiffened-gas phase of the mixture (physics.md Sec. 2).

    Parameters
    ----------
    gamma : float
        Stiffened-gas ``g``.
    p_inf : float
        Stiffening pressure ``pi`` (Pa).
    rho : float
        Phase density ahead of the shock (kg/m^3).
    alpha : float
        Volume fraction ahead of the shock.
    cv : float or None, optional
        Specific heat at constant volume (J/kg/K); if given, temperatures are
        reported with ``T = (p + pi) / ((g - 1) rho cv)``.
    """

    gamma: float
    p_inf: float
    rho: float
    alpha: float
    cv: float | None = None


def _as_phase(ph) -> Phase:
    """Accept a :class:`Phase`, a mapping or a tuple ``(gamma, p_inf, rho, alpha[, cv])``."""
    if isinstance(ph, Phase):
        return ph
    if isinstance(ph, Mapping):
        d = dict(ph)
        aliases = {"g": "gamma", "pi": "p_inf", "rho0": "rho", "rho_0": "rho",
                   "alpha0": "alpha", "alpha_0": "alpha"}
        for k_old, k_new in aliases.items():
            if k_old in d and k_new not in d:
                d[k_new] = d.pop(k_old)
        return Phase(gamma=float(d["gamma"]), p_inf=float(d.get("p_inf", 0.0)),
                     rho=float(d["rho"]), alpha=float(d["alpha"]),
                     cv=None if d.get("cv") is None else float(d["cv"]))
    return Phase(*ph)


def _phases(phases: Sequence) -> list[Phase]:
    out = [_as_phase(p) for p in phases]
    s = sum(p.alpha for p in out)
    if abs(s - 1.0) > 1e-10:
        raise ValueError(f"volume fractions must sum to 1, got {s!r}")
    return out


def hugoniot_volume_ratio(gamma, p_inf, p0, p):
    """Stiffened-gas Hugoniot ``v_H(p) / v0`` from ``(p0, v0)`` (physics.md Sec. 2).

    Parameters
    ----------
    gamma, p_inf : float
        EOS parameters.
    p0 : float
        Pressure ahead of the shock.
    p : float or ndarray
        Pressure behind the shock.

    Returns
    -------
    float or ndarray
        ``[(g+1)(p0+pi) + (g-1)(p+pi)] / [(g+1)(p+pi) + (g-1)(p0+pi)]``.
    """
    a0 = p0 + p_inf
    a = np.asarray(p) + p_inf
    return ((gamma + 1.0) * a0 + (gamma - 1.0) * a) / ((gamma + 1.0) * a + (gamma - 1.0) * a0)


def phase_energy(gamma, p_inf, rho, p):
    """Specific internal energy ``e = (p + g pi)/((g - 1) rho)`` (physics.md Sec. 2, q = 0)."""
    return (p + gamma * p_inf) / ((gamma - 1.0) * rho)


def phase_temperature(gamma, p_inf, rho, p, cv):
    """Temperature ``T = (p + pi)/((g - 1) rho cv)`` (physics.md Sec. 2)."""
    return (p + p_inf) / ((gamma - 1.0) * rho * cv)


def _mixture(phases: list[Phase]):
    rho_k = np.array([ph.rho for ph in phases])
    a_k = np.array([ph.alpha for ph in phases])
    rho0 = float(np.sum(a_k * rho_k))
    Y = a_k * rho_k / rho0
    return rho0, Y


def piston_jump(phases: Sequence, p0: float, u_p: float) -> dict:
    """Phase-Hugoniot shock jump driven by a piston at speed ``u_p`` (physics.md 9.4, 9.5).

    Parameters
    ----------
    phases : sequence of Phase (or mappings / tuples ``(gamma, p_inf, rho, alpha[, cv])``)
        State ahead of the shock; volume fractions must sum to 1.
    p0 : float
        Equilibrium pressure ahead (Pa).
    u_p : float
        Piston (= post-shock material) speed, > 0 (m/s).

    Returns
    -------
    dict
        ``sigma`` shock speed (lab frame, material at rest ahead);
        ``p1`` post-shock pressure; ``rho0``, ``rho1`` mixture densities;
        ``v0``, ``v1`` mixture specific volumes; ``Y`` mass fractions (list);
        ``alpha_k1``, ``rho_k1`` post-shock volume fractions and densities
        (lists, same order as ``phases``); ``e0``, ``e1`` mixture specific
        internal energies from the EOS; ``T_k0``, ``T_k1`` (lists; ``None``
        for a phase without ``cv``).

    Notes
    -----
    Solves ``(p - p0)(v0 - sum_k Y_k v_H,k(p)) = u_p^2`` for ``p > p0`` by a
    bracketed root (:func:`scipy.optimize.brentq`), then
    ``sigma = u_p v0 / (v0 - v1)``, ``alpha_k1 = Y_k v_k1 / v1``.
    """
    phs = _phases(phases)
    if not u_p > 0.0:
        raise ValueError("u_p must be positive (compressive piston)")
    rho0, Y = _mixture(phs)
    v0 = 1.0 / rho0
    v_k0 = np.array([1.0 / ph.rho for ph in phs])

    def v_mix(p):
        return float(sum(Y[i] * v_k0[i] * hugoniot_volume_ratio(ph.gamma, ph.p_inf, p0, p)
                         for i, ph in enumerate(phs)))

    def resid(p):
        return (p - p0) * (v0 - v_mix(p)) - u_p * u_p

    # Bracket: start from a weak-shock estimate, grow geometrically.
    scale = max(abs(p0) + min(ph.p_inf for ph in phs), 1.0)
    dp = u_p * u_p * rho0  # acoustic-order lower guess of p - p0 (u_p^2 / v0)
    p_hi = p0 + max(dp, 1e-12 * scale)
    for _ in range(4000):
        if resid(p_hi) > 0.0:
            break
        dp = (p_hi - p0) * 2.0
        p_hi = p0 + dp
    else:  # pragma: no cover
        raise RuntimeError("could not bracket the jump pressure")
    p1 = float(brentq(resid, p0, p_hi, xtol=1e-14 * (abs(p_hi) + scale),
                      rtol=4.0 * np.finfo(float).eps, maxiter=500))

    v_k1 = np.array([v_k0[i] * hugoniot_volume_ratio(ph.gamma, ph.p_inf, p0, p1)
                     for i, ph in enumerate(phs)])
    v1 = float(np.sum(Y * v_k1))
    sigma = u_p * v0 / (v0 - v1)
    alpha_k1 = Y * v_k1 / v1
    rho_k1 = 1.0 / v_k1
    e0 = float(sum(Y[i] * phase_energy(ph.gamma, ph.p_inf, ph.rho, p0) for i, ph in enumerate(phs)))
    e1 = float(sum(Y[i] * phase_energy(ph.gamma, ph.p_inf, rho_k1[i], p1) for i, ph in enumerate(phs)))
    T_k0 = [None if ph.cv is None else float(phase_temperature(ph.gamma, ph.p_inf, ph.rho, p0, ph.cv))
            for ph in phs]
    T_k1 = [None if ph.cv is None else float(phase_temperature(ph.gamma, ph.p_inf, rho_k1[i], p1, ph.cv))
            for i, ph in enumerate(phs)]
    return {
        "sigma": float(sigma),
        "p1": p1,
        "p0": float(p0),
        "u_p": float(u_p),
        "rho0": rho0,
        "rho1": 1.0 / v1,
        "v0": v0,
        "v1": v1,
        "Y": [float(y) for y in Y],
        "alpha_k1": [float(a) for a in alpha_k1],
        "rho_k1": [float(r) for r in rho_k1],
        "e0": e0,
        "e1": e1,
        "T_k0": T_k0,
        "T_k1": T_k1,
    }


def _state(phases, p, rho, alpha):
    phs = _phases(phases) if alpha is None else [_as_phase(ph) for ph in phases]
    g = np.array([ph.gamma for ph in phs])
    pi = np.array([ph.p_inf for ph in phs])
    r = np.array([ph.rho for ph in phs]) if rho is None else np.asarray(rho, dtype=float)
    a = np.array([ph.alpha for ph in phs]) if alpha is None else np.asarray(alpha, dtype=float)
    c2 = g * (p + pi) / r
    return a, r, c2


def wood_speed(phases: Sequence, p: float, rho=None, alpha=None) -> float:
    """Wood (mechanical-equilibrium) mixture sound speed (physics.md Sec. 1.1).

    ``1/(rho c_W^2) = sum_k alpha_k / (rho_k c_k^2)``, ``c_k^2 = g_k (p + pi_k)/rho_k``,
    ``rho = sum_k alpha_k rho_k``.

    Parameters
    ----------
    phases : sequence of Phase (or mappings / tuples)
        Phase EOS parameters (and, by default, their ``rho`` and ``alpha``).
    p : float
        Equilibrium pressure.
    rho, alpha : array_like, optional
        Override the phase densities / volume fractions.

    Returns
    -------
    float
        ``c_W``.
    """
    a, r, c2 = _state(phases, p, rho, alpha)
    rho_m = float(np.sum(a * r))
    return float(np.sqrt(1.0 / (rho_m * np.sum(a / (r * c2)))))


def frozen_speed(phases: Sequence, p: float, rho=None, alpha=None) -> float:
    """Frozen mixture sound speed ``c_f^2 = sum_k Y_k c_k^2`` (physics.md Sec. 1.1).

    Parameters
    ----------
    phases, p, rho, alpha
        As in :func:`wood_speed`.

    Returns
    -------
    float
        ``c_f``, with ``Y_k = alpha_k rho_k / rho``.
    """
    a, r, c2 = _state(phases, p, rho, alpha)
    Y = a * r / np.sum(a * r)
    return float(np.sqrt(np.sum(Y * c2)))
