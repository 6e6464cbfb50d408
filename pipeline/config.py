"""The configuration contract: defaults, loading, overrides and validation.

A study is described by one YAML file (design.md, section 3; SI units everywhere).  Loading it goes
through four steps, and every step reports problems as :class:`ConfigError`, never as another exception:

1. **Read** the file (UTF-8, an optional byte-order mark is ignored) and parse it as YAML.  The loader is
   PyYAML's safe loader with one change: floats written without a dot or without a signed exponent
   (``1e5``, ``3.1139e9``, ``1.0e5``) are read as floats, as YAML 1.2 does, instead of as strings.
2. **Merge** the file over :data:`DEFAULTS` (the paper study) key by key.  A key that the file leaves out
   keeps its default; ``porosity: null`` switches the random porosity off (a deterministic run).
   Blocks with a ``type`` discriminator (``initial``, ``boundary.left``, ``boundary.right``,
   ``porosity.field``) are *replaced* instead of merged when the file names a different ``type`` than the
   default, so ``initial: {type: riemann, ...}`` does not inherit the uniform bed's keys and
   ``boundary.left: {type: wall}`` does not inherit the piston velocity.
3. **Override**: each ``"key.path=value"`` string (``-s`` on the command line, Snakemake ``--config``) sets
   one key after the merge; the value is parsed as YAML (``porosity.sigma=[0.03]``, ``grid.cells=400``,
   ``porosity=null``, ``analysis.probe.x=0.007``).  A mapping value is merged into the block it
   names by the same rules as a file (``model={order: 1, cfl: 0.8}`` keeps ``model.limiter``).  The key path must exist in the contract.  An override
   below a block that is null or absent starts that block from its default (``porosity.sigma=[0.03]``
   after ``porosity: null`` restores the default porosity block with the new sigma).  Overrides are point
   edits: ``initial.type=riemann`` keeps the uniform keys, which riemann simply ignores.
4. **Validate** every key and build a frozen :class:`Config`.  All problems are collected and reported
   together, one line each, in the form ``<key.path>: expected <what>, got <repr of given>``, e.g.
   ``grid.cells: expected an integer >= 4, got 2`` or ``model.limitr: unknown key (did you mean
   'limiter'?)``.

Type rules (one choice, applied everywhere):

* ``bool`` is never a number.  An ``int`` is accepted where a float is expected (and stored as float).
* Where an integer is expected (``grid.cells``, ``model.order``, ``monte_carlo.*`` counts and seed), only
  an integer is accepted: a float such as ``200.0`` is rejected even if integral.
* NaN and infinities are rejected wherever a float is expected.
* Strings are never converted to numbers by :func:`config_from_dict`; only the YAML loader turns text into
  numbers.
* A scalar ``porosity.sigma`` or ``analysis.T_ig`` is promoted to a one-element tuple; lists are stored as
  tuples.
* ``study`` must match ``[A-Za-z0-9_.-]+`` and must not be only dots (it becomes a directory name).
* Keys that a block's ``type`` makes irrelevant may be absent or null; when present they are still
  checked (``boundary.<side>.velocity`` for a wall, the uniform keys for a riemann problem, ...).
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import itertools
import math
import numbers
import os
import re
import reprlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import yaml

__all__ = [
    "DEFAULTS",
    "ConfigError",
    "Config",
    "Model",
    "Phase",
    "Materials",
    "ConfigurationEnergy",
    "Grid",
    "Time",
    "State",
    "Initial",
    "Side",
    "Boundary",
    "Hotspot",
    "Reaction",
    "Field",
    "Porosity",
    "MonteCarlo",
    "Probe",
    "Analysis",
    "Output",
    "RareEvent",
    "Sensitivity",
    "SensitivityInput",
    "Mlmc",
    "load_config",
    "config_from_dict",
    "parse_override",
    "default_config",
    "yaml_load",
]

# ----------------------------------------------------------------------------------------------------
# Defaults: design.md section 3 (the paper study) plus the extension keys.
# ----------------------------------------------------------------------------------------------------

#: The default configuration: ``configs/paper.yaml`` (the paper study, physics.md section 11) read once at
#: import, as a nested dict of plain YAML values.  That file *is* the defaults; there is no second copy in the
#: repository, so "paper" means one thing.  A non-editable install (``pip install .``) has no ``configs/``:
#: the build copies the file into the package as ``pipeline/defaults/paper.yaml`` (pyproject.toml
#: ``[tool.setuptools.package-dir]``), which is read first where it exists.  Treat the dict as read-only; the
#: loader always works on a deep copy.
PACKAGED_DEFAULTS_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "defaults", "paper.yaml")
REPOSITORY_DEFAULTS_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs",
                                        "paper.yaml")
DEFAULTS_FILE = PACKAGED_DEFAULTS_FILE if os.path.isfile(PACKAGED_DEFAULTS_FILE) else REPOSITORY_DEFAULTS_FILE


def _load_defaults() -> dict[str, Any]:
    try:
        with open(DEFAULTS_FILE, encoding="utf-8-sig") as fh:
            data = yaml_load(fh.read())
    except OSError as exc:  # pragma: no cover - neither the packaged copy nor the repository's configs/
        raise ImportError(f"{DEFAULTS_FILE}: cannot read the default study (reinstall with pip install . or "
                          f"pip install -e .): {exc.strerror}") from None
    if not isinstance(data, dict):  # pragma: no cover
        raise ImportError(f"{DEFAULTS_FILE}: expected a mapping of config keys")
    return data


# Allowed values of the enumerated keys.
FLOWS = ("kapila", "kapila_configuration", "finite_rate")
ORDERS = (1, 2)
LIMITERS = ("minmod", "vanleer")
STAR_STATES = ("isentrope", "hugoniot")
INITIAL_TYPES = ("uniform", "riemann")
BOUNDARY_TYPES = ("piston", "wall", "transmissive")
PREFACTORS = ("gas_mass_fraction", "solid_mass_fraction")
FIELD_TYPES = ("white_noise", "exponential", "gaussian")
#: Limits of a physical bed (porosity.field.grain_size, pipeline/run/fields.py): at most this many grains in the
#: bed, and for the Gaussian covariance a grain no shorter than correlation_length / this ratio (its
#: circulant embedding holds >= 8 correlation lengths of grains).
MAX_GRAINS = 1 << 20
GAUSSIAN_MAX_LENGTH_RATIO = 1000.0
OUTPUT_FIELDS = ("alpha_s", "rho", "u", "p", "T_s", "T_ps", "rate", "E_hs", "inflow_fraction", "T_c", "p_s", "p_g",
                 "rho_s", "rho_g", "total_energy", "solid_internal_energy", "gas_internal_energy", "hotspot_energy")
#: the fields the energy audit integrates (docs/energy.md, pipeline/run/audit.py), saved when output.energy_audit is on
AUDIT_FIELDS = ("alpha_s", "rho", "u", "p_s", "p_g", "rho_s", "rho_g", "total_energy", "solid_internal_energy",
                "gas_internal_energy", "hotspot_energy")
#: hot-spot heat sources (physics.md 5.5; docs/energy.md)
HOTSPOT_SOURCES = ("configuration", "dissipation")
DTYPES = ("float32", "float64")
RARE_METHODS = ("subset",)
RARE_PERFORMANCES = ("T_ps_max", "front_probe")
SENSITIVITY_METHODS = ("sobol", "morris")
#: ``solver``: one realization of the study; ``ishigami`` / ``linear``: analytic test functions of the inputs
#: (docs/sensitivity.md), run through the same sampling, chunk and index code as the solver
SENSITIVITY_MODELS = ("solver", "ishigami", "linear")
DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "truncated_normal")
#: the per-realization scalars a sensitivity study can ask of the solver (pipeline/sensitivity/analysis.py)
SOLVER_QUANTITIES = ("peak_T_ps", "front_peak", "residence_time", "rate_integral", "log_rate_integral")
ANALYTIC_QUANTITIES = ("y",)
#: Per-realization quantities of the multilevel Monte Carlo study (pipeline/mlmc/runs.py): expectations, and
#: the quantities whose exceedance P[g > T] it estimates.
MLMC_QUANTITIES = ("peak_T_ps", "front_probe", "mean_rate_spacetime", "mean_time_above")
MLMC_EXCEEDANCE = ("peak_T_ps", "front_probe")
#: Defaults of the keys of an ``mlmc`` block that a study may leave out (the block itself is optional).
MLMC_DEFAULTS = {"start_levels": 3, "initial_samples": 20, "thresholds": None,
                 "smoothing": {"width": 20.0, "rate": 1.0}, "chunk_size": 20, "max_rounds": 6, "seed": None}

_PHASE_KEYS = ("gamma", "p_inf", "cv", "rho")
_STATE_KEYS = ("alpha_s", "rho_s", "rho_g", "u", "p")
_SIDE_KEYS = ("type", "velocity")

# Every valid key path: a dict is a block, None a leaf.  The single source of truth for unknown-key
# detection and for checking override paths.
_SCHEMA: dict[str, Any] = {
    "study": None,
    "preset": None,
    "model": {**dict.fromkeys(("flow", "order", "limiter", "cfl", "star_state")),
              "compaction": dict.fromkeys(("mu_acc", "tau"))},
    "materials": {"solid": dict.fromkeys(_PHASE_KEYS), "gas": dict.fromkeys(_PHASE_KEYS)},
    "configuration_energy": dict.fromkeys(("A", "m", "n", "alpha_s0")),
    "grid": dict.fromkeys(("length", "cells")),
    "time": dict.fromkeys(("t_end", "output_interval")),
    "initial": {
        **dict.fromkeys(("type", "alpha_s", "p", "u", "rho_s", "rho_g", "x0")),
        "left": dict.fromkeys(_STATE_KEYS),
        "right": dict.fromkeys(_STATE_KEYS),
    },
    "boundary": {"left": dict.fromkeys(_SIDE_KEYS), "right": dict.fromkeys(_SIDE_KEYS)},
    "hotspot": dict.fromkeys(("conductivity", "profile_exponent", "pore_radius", "energy_budget", "source",
                              "dissipation_fraction")),
    "reaction": dict.fromkeys(("Z", "T_activation", "prefactor")),
    "porosity": {
        "mean": None,
        "sigma": None,
        "field": dict.fromkeys(("type", "correlation_length", "grain_size")),
        "bounds": None,
    },
    "monte_carlo": dict.fromkeys(("realizations", "chunk_size", "seed", "max_failed_fraction")),
    "analysis": {"T_ig": None, "probe": dict.fromkeys(("x", "t", "follow_front", "front_window"))},
    "output": dict.fromkeys(("fields", "dtype", "energy_audit")),
    "sweep": None,  # {key.path: [values], mode: product | zip}; checked by _check_sweep
    "rare_event": {
        **dict.fromkeys(("method", "performance", "p0", "n_per_level", "max_levels", "seed")),
        "targets": dict.fromkeys(("T_ig", "p_min")),
    },
    # global sensitivity analysis (docs/sensitivity.md); absent or null = none.  ``inputs`` maps config key
    # paths to distributions and is checked by _check_sensitivity
    "sensitivity": dict.fromkeys(("method", "model", "N", "seed", "sigma_index", "microstructure", "quantities",
                                  "T_ig", "chunk_size", "confidence", "resamples", "tolerance", "levels",
                                  "inputs")),
    "mlmc": {
        **dict.fromkeys(("cells", "start_levels", "initial_samples", "thresholds", "chunk_size", "max_rounds",
                         "seed")),
        "quantities": dict.fromkeys(MLMC_QUANTITIES),
        "exceedance": dict.fromkeys(MLMC_EXCEEDANCE),
        "smoothing": dict.fromkeys(("width", "rate")),
    },
}
#: Values of the optional keys of a ``sensitivity`` block (the block itself is absent from the defaults).
SENSITIVITY_DEFAULTS = {"method": "sobol", "model": "solver", "N": 64, "seed": None, "sigma_index": 0,
                        "microstructure": True, "quantities": None, "T_ig": None, "chunk_size": 8,
                        "confidence": 0.95, "resamples": 1000, "tolerance": 0.05, "levels": 4}
#: Key paths (or their first part) that are not model inputs of a sensitivity study.
_NOT_INPUTS = {"study": "it names the output directory", "preset": "it is a label",
               "sweep": "a sensitivity study runs one point", "sensitivity": "it describes the study itself",
               "rare_event": "it is another study", "monte_carlo": "the samples are the sensitivity design's",
               "output": "it changes no quantity", "grid.cells": "the microstructure has one normal per cell"}

SWEEP_MODES = ("product", "zip")
#: Key paths a sweep may not vary: the output directory, and sigma (always the inner sweep).
_UNSWEEPABLE = {"study": "it names the output directory",
                "porosity.sigma": "sigma is always the inner sweep; list it in porosity.sigma",
                "sweep": "a sweep cannot sweep itself",
                "sensitivity": "a sensitivity study runs one point"}

# Blocks whose ``type`` selects which other keys matter: a file block with a different type replaces the
# default block instead of being merged into it.
_TYPED_BLOCKS = {("initial",), ("boundary", "left"), ("boundary", "right"), ("porosity", "field")}

_STUDY_RE = re.compile(r"[A-Za-z0-9_.-]+")


# ----------------------------------------------------------------------------------------------------
# Errors
# ----------------------------------------------------------------------------------------------------


class ConfigError(Exception):
    """A configuration that cannot be used.

    Attributes
    ----------
    errors : list of str
        One line per problem, each ``<key.path or file>: <message>``.  ``str(error)`` joins them with
        newlines, so the CLI can print it to stderr as is.
    """

    def __init__(self, errors: str | Iterable[str]):
        if isinstance(errors, str):
            errors = [errors]
        self.errors: list[str] = [str(e) for e in errors]
        super().__init__(self.errors)

    def __str__(self) -> str:
        return "\n".join(self.errors)


_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxdict = 4
_REPR.maxlist = 6
_REPR.maxtuple = 6
_REPR.maxset = 6
_REPR.maxfrozenset = 6
_REPR.maxstring = 60
_REPR.maxlong = 40
_REPR.maxother = 60


def _show(value: Any) -> str:
    """A short, one-line, never-failing repr of a user-supplied value."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a hostile __repr__
        text = f"<{type(value).__name__}>"
    return text.replace("\n", "\\n")


def _key_text(key: Any) -> str:
    """A key as it appears in a key path: plain if it is a simple printable string, else its repr."""
    if isinstance(key, str) and key and key.isprintable() and len(key) <= 60 and ": " not in key:
        return key
    return _show(key)


def _join(path: str, key: Any) -> str:
    return f"{path}.{_key_text(key)}" if path else _key_text(key)


_MISSING = object()  # a key that is not there
_MAX_ITEM_ERRORS = 5  # per list, further invalid elements are summarised in one line


class _Checker:
    """Collects error lines while a configuration is validated."""

    def __init__(self) -> None:
        self.errors: list[str] = []

    def err(self, path: str, what: str, got: Any, hint: str = "") -> None:
        given = "nothing (the key is missing)" if got is _MISSING else _show(got)
        self.errors.append(f"{path}: expected {what}, got {given}{hint}")

    def unknown(self, path: str, key: Any, allowed: Iterable[str], suffix: str = "") -> None:
        allowed = list(allowed)
        close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
        if close:
            hint = f"did you mean {close[0]!r}?"
        else:
            hint = "valid keys: " + ", ".join(allowed)
        self.errors.append(f"{_join(path, key)}: unknown key ({hint}){suffix}")

    def block(self, value: Any, path: str, schema: Mapping[str, Any]) -> Mapping | None:
        """Check that ``value`` is a mapping with only the keys of ``schema``; None if not a mapping."""
        if not isinstance(value, Mapping):
            self.err(path, "a mapping with keys " + ", ".join(schema), value)
            return None
        for key in value:
            if not (isinstance(key, str) and key in schema):
                self.unknown(path, key, schema)
        return value


# ----------------------------------------------------------------------------------------------------
# Value checks.  Each returns the converted value, or None when the value is missing or invalid (an
# error is then recorded unless the key is optional and missing/null).
# ----------------------------------------------------------------------------------------------------


def _as_float(v: Any) -> float | None:
    """A finite float from an int or float (not bool); None otherwise."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        return None
    try:
        x = float(v)
    except (OverflowError, ValueError, TypeError):
        return None
    return x if math.isfinite(x) else None


def _as_int(v: Any) -> int | None:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        return None
    try:
        return int(v)
    except (OverflowError, ValueError, TypeError):
        return None


def _num(x: float) -> str:
    return f"{x:g}"


def _range_text(noun: str, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"{noun} in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{noun} {'>' if lo_open else '>='} {_num(lo)}"
    if hi is not None:
        return f"{noun} {'<' if hi_open else '<='} {_num(hi)}"
    return noun


def _in_range(x: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (x <= lo if lo_open else x < lo):
        return False
    if hi is not None and (x >= hi if hi_open else x > hi):
        return False
    return True


def _fetch(d: Mapping, key: str, path: str, optional: bool) -> tuple[str, Any]:
    """(key path, value); the value is _MISSING if absent, or if null and the key is optional."""
    p = _join(path, key)
    v = d.get(key, _MISSING)
    if optional and v is None:
        v = _MISSING
    return p, v


def _float(ck: _Checker, d: Mapping, key: str, path: str, lo=None, hi=None, *, lo_open=True,
           hi_open=True, optional=False, what: str | None = None, noun: str = "a float") -> float | None:
    what = what or _range_text(noun, lo, hi, lo_open, hi_open)
    p, v = _fetch(d, key, path, optional)
    if v is _MISSING:
        if not optional:
            ck.err(p, what, v)
        return None
    x = _as_float(v)
    if x is None or not _in_range(x, lo, hi, lo_open, hi_open):
        ck.err(p, what, v)
        return None
    return x


def _int(ck: _Checker, d: Mapping, key: str, path: str, lo: int | None = None,
         choices: tuple[int, ...] | None = None) -> int | None:
    if choices is not None:
        what = "one of " + ", ".join(str(c) for c in choices) + " (an integer)"
    else:
        what = _range_text("an integer", lo, None, False, True)
    p, v = _fetch(d, key, path, False)
    x = None if v is _MISSING else _as_int(v)
    if x is None or (lo is not None and x < lo) or (choices is not None and x not in choices):
        ck.err(p, what, v)
        return None
    return x


def _choice(ck: _Checker, d: Mapping, key: str, path: str, choices: tuple[str, ...]) -> str | None:
    what = "one of " + ", ".join(repr(c) for c in choices)
    p, v = _fetch(d, key, path, False)
    if isinstance(v, str) and v in choices:
        return v
    hint = ""
    if isinstance(v, str):
        close = difflib.get_close_matches(v, choices, n=1, cutoff=0.6)
        if close:
            hint = f" (did you mean {close[0]!r}?)"
    ck.err(p, what, v, hint)
    return None


def _bool(ck: _Checker, d: Mapping, key: str, path: str) -> bool | None:
    p, v = _fetch(d, key, path, False)
    if isinstance(v, bool):
        return v
    ck.err(p, "true or false", v)
    return None


def _float_list(ck: _Checker, d: Mapping, key: str, path: str, lo: float, lo_open: bool,
                increasing: bool = False) -> tuple[float, ...] | None:
    """A non-empty list of finite floats >= / > lo; a scalar is promoted to a one-element tuple."""
    elem = _range_text("a float", lo, None, lo_open, True)
    what = f"a non-empty list of floats {'>' if lo_open else '>='} {_num(lo)}"
    if increasing:
        what += ", strictly increasing"
    p, v = _fetch(d, key, path, False)
    if v is _MISSING:
        ck.err(p, what, v)
        return None
    if isinstance(v, (list, tuple)):
        items = list(v)
    elif _as_float(v) is not None or isinstance(v, numbers.Real) and not isinstance(v, bool):
        items = [v]
    else:
        ck.err(p, what, v)
        return None
    if not items:
        ck.err(p, what, v)
        return None
    out: list[float] = []
    bad = 0
    for i, item in enumerate(items):
        x = _as_float(item)
        if x is None or not _in_range(x, lo, None, lo_open, True):
            bad += 1
            if bad <= _MAX_ITEM_ERRORS:
                ck.err(f"{p}[{i}]", elem, item)
        else:
            out.append(x)
    if bad:
        if bad > _MAX_ITEM_ERRORS:
            ck.err(p, what, v, f" ({bad} invalid elements in all)")
        return None
    if increasing and any(b <= a for a, b in zip(out, out[1:])):
        ck.err(p, what, v)
        return None
    return tuple(out)


# ----------------------------------------------------------------------------------------------------
# The configuration dataclasses
# ----------------------------------------------------------------------------------------------------


class _Block:
    """``to_dict`` of a block whose YAML form is its fields in declaration order: nested blocks as mappings,
    tuples as lists; with ``_omit_none`` the keys whose value is None are left out (optional keys that the
    block's type does not use)."""

    _omit_none = False

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and self._omit_none:
                continue
            d[f.name] = v.to_dict() if isinstance(v, _Block) else list(v) if isinstance(v, tuple) else v
        return d



@dataclass(frozen=True)
class Model:
    """Flow model and numerics (physics.md sections 1 and 4).

    flow: ``kapila`` (F0) | ``kapila_configuration`` (F1) | ``finite_rate`` (F2); order: 1 | 2 (MUSCL +
    SSP-RK2); limiter: ``minmod`` | ``vanleer``; cfl in (0, 1]; star_state: ``isentrope`` | ``hugoniot``
    (phase star states of the HLLC solver).
    """

    flow: str
    order: int
    limiter: str
    cfl: float
    star_state: str
    mu_acc: float  # model.compaction.mu_acc (F2)
    tau: float | None  # model.compaction.tau (F2): a fixed relaxation time (s), or None

    def to_dict(self) -> dict[str, Any]:
        return {"flow": self.flow, "order": self.order, "limiter": self.limiter, "cfl": self.cfl,
                "star_state": self.star_state, "compaction": {"mu_acc": self.mu_acc, "tau": self.tau}}


@dataclass(frozen=True)
class Phase(_Block):
    """Stiffened-gas phase: gamma (> 1), p_inf (Pa, >= 0), cv (J/kg/K, > 0), reference rho (kg/m3, > 0)."""

    gamma: float
    p_inf: float
    cv: float
    rho: float


@dataclass(frozen=True)
class Materials(_Block):
    """The two phases: ``solid`` (HMX) and ``gas`` (air in the pores)."""

    solid: Phase
    gas: Phase


@dataclass(frozen=True)
class ConfigurationEnergy(_Block):
    """B_s(alpha_s) parameters (physics.md section 3): A (J/kg, >= 0), m (> 0), n (>= 1), alpha_s0 in [0, 1)."""

    A: float
    m: float
    n: float
    alpha_s0: float


@dataclass(frozen=True)
class Grid(_Block):
    """Uniform grid on [0, length] (m, > 0) with ``cells`` (integer >= 4) cells."""

    length: float
    cells: int


@dataclass(frozen=True)
class Time(_Block):
    """End time t_end (s, > 0) and output frame interval (s, in (0, t_end])."""

    t_end: float
    output_interval: float


@dataclass(frozen=True)
class State(_Block):
    """One side of a Riemann problem: alpha_s in (0, 1), phase densities rho_s, rho_g (> 0), u, p (> 0)."""

    alpha_s: float
    rho_s: float
    rho_g: float
    u: float
    p: float


@dataclass(frozen=True)
class Initial:
    """Initial state.

    ``type == "uniform"``: a uniform bed with alpha_s in (0, 1), p (> 0), u and optional phase densities
    rho_s, rho_g (None = ``materials.<phase>.rho``).  ``type == "riemann"``: states ``left`` for
    x < x0 and ``right`` for x > x0, with x0 strictly inside (0, grid.length).  Fields the type does not
    use are None unless they were given (they are then valid but ignored).
    """

    type: str
    alpha_s: float | None = None
    p: float | None = None
    u: float | None = None
    rho_s: float | None = None
    rho_g: float | None = None
    x0: float | None = None
    left: State | None = None
    right: State | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": self.type}
        uniform = self.type == "uniform"
        for key in ("alpha_s", "p", "u", "rho_s", "rho_g"):
            value = getattr(self, key)
            if uniform or value is not None:
                d[key] = value
        for key in ("x0", "left", "right"):
            value = getattr(self, key)
            if value is not None:
                d[key] = value.to_dict() if isinstance(value, State) else value
        return d


@dataclass(frozen=True)
class Side(_Block):
    """A boundary: type ``piston`` | ``wall`` | ``transmissive``; velocity (m/s) required for a piston,
    ignored (and None unless given) otherwise."""

    _omit_none = True

    type: str
    velocity: float | None = None


@dataclass(frozen=True)
class Boundary(_Block):
    """Left (x = 0) and right (x = length) boundaries."""

    left: Side
    right: Side


@dataclass(frozen=True)
class Hotspot(_Block):
    """Pore-surface temperature model (physics.md section 5).

    conductivity lambda_s (W/m/K, > 0), profile_exponent n (>= 1), pore_radius R_g0 (m, > 0, or ``"grain"``:
    one pore per grain of porosity.field.grain_size, see :attr:`Config.resolved_pore_radius`) and
    energy_budget: ``"auto"`` (u_p^2/2 of the left piston, see :attr:`Config.resolved_energy_budget`) or a
    float in J/kg (> 0) against which the deposited heat E_hs is compared.  source: ``configuration`` (the
    paper's beta_s Rdot, physics.md 5.5: not paid for by the flow) | ``dissipation`` (F2 only: the fraction
    dissipation_fraction in [0, 1] of the solid's dissipation in the finite-rate relaxation, taken out of the
    flow's energy; docs/energy.md).
    """

    conductivity: float
    profile_exponent: float
    pore_radius: str | float
    energy_budget: str | float = "auto"
    source: str = "configuration"
    dissipation_fraction: float = 1.0


@dataclass(frozen=True)
class Reaction(_Block):
    """Arrhenius rate (physics.md 6.1): Z (1/s, >= 0), T_activation (K, > 0), prefactor
    ``gas_mass_fraction`` | ``solid_mass_fraction``."""

    Z: float
    T_activation: float
    prefactor: str


@dataclass(frozen=True)
class Field(_Block):
    """Random-field model of the initial porosity: type ``white_noise`` | ``exponential`` | ``gaussian``;
    correlation_length (m, > 0) required for the correlated types, else None unless given; grain_size (m, in
    [grid.length / MAX_GRAINS, grid.length]; for ``gaussian`` also >= correlation_length /
    GAUSSIAN_MAX_LENGTH_RATIO) or None: a physical bed of grains of that length, the same on every grid,
    or a per-cell field that depends on grid.cells (physics.md 6.2)."""

    _omit_none = True

    type: str
    correlation_length: float | None = None
    grain_size: float | None = None


@dataclass(frozen=True)
class Porosity(_Block):
    """Random initial alpha_s(x) (physics.md 6.2): mean in (0, 1), the study's standard deviations
    ``sigma`` (tuple of floats >= 0), the field model and the truncation ``bounds`` (lo, hi) with
    0 < lo < mean < hi < 1."""

    mean: float
    sigma: tuple[float, ...]
    field: Field
    bounds: tuple[float, float]


@dataclass(frozen=True)
class MonteCarlo(_Block):
    """Ensemble size per sigma (``realizations`` >= 1), realizations per workflow task (``chunk_size``
    >= 1), root ``seed`` (>= 0) and the tolerated fraction of failed realizations (in [0, 1])."""

    realizations: int
    chunk_size: int
    seed: int
    max_failed_fraction: float


@dataclass(frozen=True)
class Probe(_Block):
    """The (x_h, t_h) probe: x is ``"auto"`` (on the ensemble-mean front at t) or a position in
    [0, length]; t in (0, t_end]; follow_front also reports each realization's own front: the peak T_ps
    within +-front_window (m, >= 0; rounded to whole cells) of it."""

    x: str | float
    t: float
    follow_front: bool
    front_window: float


@dataclass(frozen=True)
class Analysis(_Block):
    """Ignition thresholds ``T_ig`` (K; positive, strictly increasing) and the probe."""

    T_ig: tuple[float, ...]
    probe: Probe


@dataclass(frozen=True)
class Output(_Block):
    """Saved fields (non-empty, unique, from ``OUTPUT_FIELDS``) and their dtype (float32 | float64);
    energy_audit: also save the AUDIT_FIELDS in float64 and write the energy audit (docs/energy.md)."""

    fields: tuple[str, ...]
    dtype: str
    energy_audit: bool = False


@dataclass(frozen=True)
class Sweep:
    """A parameter study over config keys: ``keys`` (dotted key paths), ``values`` (per key, the resolved
    values, distinct) and ``mode``: ``product`` (every combination, the first key varying slowest) or
    ``zip`` (the i-th values of every key together; equal lengths).  sigma stays the inner sweep of
    every point."""

    mode: str
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]

    def points(self) -> list[tuple[tuple[str, Any], ...]]:
        """((key, value), ...) of every point in sweep order."""
        if self.mode == "zip":
            combos = list(zip(*self.values))
        else:
            combos = list(itertools.product(*self.values))
        return [tuple(zip(self.keys, combo)) for combo in combos]

    def shape(self) -> tuple[int, ...]:
        """Points per key in product mode, (number of points,) in zip mode."""
        return (len(self.values[0]),) if self.mode == "zip" else tuple(len(v) for v in self.values)

    def to_dict(self) -> dict[str, Any]:
        return {"mode": self.mode, **{k: list(v) for k, v in zip(self.keys, self.values)}}


@dataclass(frozen=True)
class RareEvent:
    """Subset simulation (physics.md 6.5, pipeline/rare/subset.py): ``method`` (subset), the performance function
    (``T_ps_max`` or ``front_probe``), level probability ``p0`` in (0, 0.5] with p0 n_per_level an integer
    dividing ``n_per_level``, ``max_levels`` >= 1, ``seed`` (None = monte_carlo.seed) and the targets:
    thresholds ``T_ig`` (K, increasing) and ``p_min`` in (0, 1), the probability down to which the curve
    is followed."""

    method: str
    performance: str
    p0: float
    n_per_level: int
    max_levels: int
    seed: int | None
    T_ig: tuple[float, ...]
    p_min: float

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "performance": self.performance, "p0": self.p0,
                "n_per_level": self.n_per_level, "max_levels": self.max_levels, "seed": self.seed,
                "targets": {"T_ig": list(self.T_ig), "p_min": self.p_min}}


@dataclass(frozen=True)
class SensitivityInput(_Block):
    """One uncertain input of a sensitivity study: ``distribution`` uniform | log_uniform (``bounds`` [lo, hi],
    SI, 0 < lo for log_uniform) | normal (``mean``, ``sd`` > 0) | truncated_normal (``mean``, ``sd``, ``bounds``);
    ``group``: optional name of a group of inputs whose indices are computed together (SALib groups)."""

    _omit_none = True

    distribution: str
    bounds: tuple[float, float] | None = None
    mean: float | None = None
    sd: float | None = None
    group: str | None = None


@dataclass(frozen=True)
class Sensitivity:
    """Global sensitivity analysis (docs/sensitivity.md, pipeline/sensitivity/analysis.py).

    ``method``: sobol (Saltelli design on a scrambled Sobol' sequence, first-order and total indices; ``N`` base
    samples, a power of 2 >= 4) | morris (screening; ``N`` trajectories on ``levels`` grid levels); ``model``:
    solver | ishigami | linear (analytic test functions); ``inputs``: (name, SensitivityInput) pairs in order,
    the names config key paths for the solver; ``microstructure``: the standard normals behind the porosity
    field as one more input; ``quantities``: names from SOLVER_QUANTITIES (or ANALYTIC_QUANTITIES), None = all;
    ``T_ig``: the threshold (K) of residence_time, one of analysis.T_ig (None = the first); ``seed`` (None =
    monte_carlo.seed); ``sigma_index``: the field's porosity.sigma; ``chunk_size``: base samples (Sobol' rows or
    Morris trajectories) per chunk job; ``confidence``, ``resamples``: the bootstrap intervals; ``tolerance``: the
    convergence check of the indices between N/2 and N base samples.
    """

    method: str
    model: str
    N: int
    seed: int | None
    sigma_index: int
    microstructure: bool
    quantities: tuple[str, ...] | None
    T_ig: float | None
    chunk_size: int
    confidence: float
    resamples: int
    tolerance: float
    levels: int
    inputs: tuple[tuple[str, SensitivityInput], ...]

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "inputs":
                v = {name: spec.to_dict() for name, spec in v}
            elif isinstance(v, tuple):
                v = list(v)
            d[f.name] = v
        return d


@dataclass(frozen=True)
class Mlmc:
    """Multilevel Monte Carlo over grids (pipeline/mlmc/estimators.py, mlmc_runs.py): level grids ``cells`` (>= 3,
    each twice the previous; level l runs cells[l]), ``start_levels`` (levels that start with the
    ``initial_samples``, 3..len(cells)), target RMSE per expectation ``quantities`` (name -> RMSE in the
    quantity's units) and per exceedance ``exceedance`` (name -> RMSE of P[g > T], in (0, 1)) at the
    ``thresholds`` (K; None = analysis.T_ig), the smoothed indicator's width at level 0 ``smoothing_width``
    (K, >= 0; 0 = the indicator) and its decay ``smoothing_rate`` (delta_l = width 2^(-rate l)), samples per
    workflow job ``chunk_size``, passes of the adaptive algorithm the workflow runs ``max_rounds`` and the
    ``seed`` (None = monte_carlo.seed)."""

    cells: tuple[int, ...]
    start_levels: int
    initial_samples: int
    quantities: tuple[tuple[str, float], ...]
    exceedance: tuple[tuple[str, float], ...]
    thresholds: tuple[float, ...] | None
    smoothing_width: float
    smoothing_rate: float
    chunk_size: int
    max_rounds: int
    seed: int | None

    def to_dict(self) -> dict[str, Any]:
        return {"cells": list(self.cells), "start_levels": self.start_levels,
                "initial_samples": self.initial_samples, "quantities": dict(self.quantities),
                "exceedance": dict(self.exceedance),
                "thresholds": None if self.thresholds is None else list(self.thresholds),
                "smoothing": {"width": self.smoothing_width, "rate": self.smoothing_rate},
                "chunk_size": self.chunk_size, "max_rounds": self.max_rounds, "seed": self.seed}


@dataclass(frozen=True)
class Config:
    """A validated, resolved configuration (defaults + file + overrides).  Immutable and comparable.

    Attribute names are the YAML key names.  ``porosity`` is None for a deterministic run.
    """

    study: str
    preset: str
    model: Model
    materials: Materials
    configuration_energy: ConfigurationEnergy
    grid: Grid
    time: Time
    initial: Initial
    boundary: Boundary
    hotspot: Hotspot
    reaction: Reaction
    porosity: Porosity | None
    monte_carlo: MonteCarlo
    analysis: Analysis
    output: Output
    sweep: Sweep | None = None
    rare_event: RareEvent | None = None
    sensitivity: Sensitivity | None = None
    mlmc: Mlmc | None = None

    @property
    def dx(self) -> float:
        """Cell width ``grid.length / grid.cells`` (m)."""
        return self.grid.length / self.grid.cells

    def n_chunks(self) -> int:
        """Number of workflow chunks per sigma: ``ceil(realizations / chunk_size)``."""
        mc = self.monte_carlo
        return -(-mc.realizations // mc.chunk_size)

    def chunk_realizations(self, chunk: int) -> range:
        """Global realization indices of chunk ``chunk`` (0-based); the last chunk may be shorter."""
        if not 0 <= chunk < self.n_chunks():
            raise IndexError(f"chunk {chunk} out of range(0, {self.n_chunks()})")
        mc = self.monte_carlo
        start = chunk * mc.chunk_size
        return range(start, min(start + mc.chunk_size, mc.realizations))

    @property
    def frame_dtype(self) -> str:
        """The stored dtype of the sampled frames: output.dtype, or float64 with output.energy_audit (the
        audit's balance closes to round-off only on float64 frames, docs/energy.md)."""
        return "float64" if self.output.energy_audit else self.output.dtype

    @property
    def resolved_energy_budget(self) -> float | None:
        """The energy budget in J/kg: the given float, or for ``"auto"`` u_p^2/2 with u_p the left piston
        velocity.  None when ``"auto"`` and the left boundary is not a piston (no budget defined)."""
        budget = self.hotspot.energy_budget
        if budget != "auto":
            return float(budget)
        left = self.boundary.left
        if left.type != "piston" or left.velocity is None:
            return None
        return 0.5 * left.velocity ** 2

    @property
    def resolved_pore_radius(self) -> float:
        """The initial pore radius R_g0 in m: the given float, or for ``"grain"`` one pore per grain of
        diameter d = porosity.field.grain_size (physics.md 6.2): the shell of one pore holds one grain's solid,
        (4/3) pi R_e^3 alpha_s = (pi/6) d^3, so R_e = (d/2) alpha_s^(-1/3) and R_g0 = R_e alpha_g^(1/3) =
        (d/2) (alpha_g/alpha_s)^(1/3) at the mean porosity (31.5 um for 100 um grains at alpha_s = 0.8)."""
        radius = self.hotspot.pore_radius
        if radius != "grain":
            return float(radius)
        a_s = self.porosity.mean
        return 0.5 * self.porosity.field.grain_size * ((1.0 - a_s) / a_s) ** (1.0 / 3.0)

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain YAML-able values (lists, not tuples), in contract order."""
        return {
            "study": self.study,
            "preset": self.preset,
            "model": self.model.to_dict(),
            "materials": self.materials.to_dict(),
            "configuration_energy": self.configuration_energy.to_dict(),
            "grid": self.grid.to_dict(),
            "time": self.time.to_dict(),
            "initial": self.initial.to_dict(),
            "boundary": self.boundary.to_dict(),
            "hotspot": self.hotspot.to_dict(),
            "reaction": self.reaction.to_dict(),
            "porosity": None if self.porosity is None else self.porosity.to_dict(),
            "monte_carlo": self.monte_carlo.to_dict(),
            "analysis": self.analysis.to_dict(),
            "output": self.output.to_dict(),
            **({} if self.sweep is None else {"sweep": self.sweep.to_dict()}),
            "rare_event": None if self.rare_event is None else self.rare_event.to_dict(),
            **({} if self.sensitivity is None else {"sensitivity": self.sensitivity.to_dict()}),
            **({} if self.mlmc is None else {"mlmc": self.mlmc.to_dict()}),
        }

    def points(self) -> list[Config]:
        """The resolved config of every sweep point (sweep order: the first key varies slowest), without
        the sweep block; ``[self]`` when there is no sweep."""
        if self.sweep is None:
            return [self]
        base = self.to_dict()
        del base["sweep"]
        out = []
        for point in self.sweep.points():
            ck = _Checker()
            d = base
            for key, value in point:
                d = _apply_path(ck, d, tuple(key.split(".")), value, "", key)
            out.append(_validate_or_raise(ck, d))
        return out

    def to_yaml(self) -> str:
        """The resolved configuration as YAML; ``load_config`` of this text gives an equal Config."""
        return yaml.dump(self.to_dict(), Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                         allow_unicode=True)


class _Dumper(yaml.SafeDumper):
    """SafeDumper writing lists of scalars in flow style (``sigma: [0.01, 0.02]``)."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(item, (list, tuple, dict)) for item in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


# ----------------------------------------------------------------------------------------------------
# YAML reading
# ----------------------------------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """PyYAML's SafeLoader, but ``1e5``, ``3.1139e9`` and ``1.0e5`` are floats (YAML 1.2 style)."""


_FLOAT_TAG = "tag:yaml.org,2002:float"
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    _FLOAT_TAG,
    re.compile(
        r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
            |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
            |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
            |[-+]?\.(?:inf|Inf|INF)
            |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)
# The dumper resolves plain scalars like the loader does, so it quotes strings such as '1e5'.
_Dumper.yaml_implicit_resolvers = _Loader.yaml_implicit_resolvers


def yaml_load(text: str) -> Any:
    """Parse YAML text with the config loader (safe; YAML 1.2 floats).  Raises yaml/other errors as is."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader


DEFAULTS: dict[str, Any] = _load_defaults()
#: Default F2 rate coefficient (docs/finite_rate.md), from configs/paper.yaml: a choice, 30x the 0.01 of the
#: authors' code comments, which gives a compaction front whose 10-90 % width is about 1 mm.
DEFAULT_MU_ACC: float = float(DEFAULTS["model"]["compaction"]["mu_acc"])


def _yaml_problem(exc: BaseException, text: str) -> str:
    """'at line L column C: problem' (1-based) for a YAML error, as one line."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or getattr(exc, "reason", None)
    if mark is None and isinstance(getattr(exc, "position", None), int):
        pos = exc.position
        line = text.count("\n", 0, pos)
        column = pos - (text.rfind("\n", 0, pos) + 1)
    elif mark is not None:
        line, column = mark.line, mark.column
    else:
        line = column = None
    if not problem:
        problem = str(exc) or type(exc).__name__
    problem = " ".join(str(problem).split())
    if line is None:
        return problem
    return f"at line {line + 1} column {column + 1}: {problem}"


def _parse_text(text: str, source: str) -> Any:
    try:
        return yaml_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: invalid YAML {_yaml_problem(exc, text)}") from None
    except RecursionError:
        raise ConfigError(f"{source}: invalid YAML: nested too deeply") from None
    except Exception as exc:  # a PyYAML constructor bug (e.g. ValueError), never let it escape
        raise ConfigError(f"{source}: invalid YAML: {' '.join(str(exc).split()) or type(exc).__name__}") from None


def _read_file(path: Any) -> tuple[str, Any]:
    """(display name, parsed YAML document) of a config file; ConfigError for any file problem."""
    try:
        fspath = os.fspath(path)
    except TypeError:
        raise ConfigError(f"{_show(path)}: expected a path to a config file, got {_show(path)}") from None
    if isinstance(fspath, bytes):
        fspath = os.fsdecode(fspath)
    name = fspath
    try:
        with open(fspath, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise ConfigError(f"{name}: cannot read config file: {reason}") from None
    except ValueError as exc:  # embedded NUL byte in the path
        raise ConfigError(f"{_show(name)}: cannot read config file: {exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{name}: cannot decode config file as UTF-8: invalid byte at offset {exc.start}"
        ) from None
    return name, _parse_text(text, name)


# ----------------------------------------------------------------------------------------------------
# Merge and overrides
# ----------------------------------------------------------------------------------------------------


def _merge(default: Any, given: Any, path: tuple[str, ...] = ()) -> Any:
    """Overlay ``given`` on ``default`` key by key (new dicts; inputs are not modified)."""
    if not (isinstance(default, Mapping) and isinstance(given, Mapping)):
        return given
    if path in _TYPED_BLOCKS and "type" in given:
        gtype = given["type"]
        if not (isinstance(gtype, str) and gtype == default.get("type")):
            return dict(given)
    out: dict[Any, Any] = {}
    for key, value in default.items():
        out[key] = _merge(value, given[key], path + (key,)) if key in given else value
    for key, value in given.items():
        if key not in out:
            out[key] = value
    return out


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """Split ``"key.path=value"`` into ``(("key", "path"), value)``; the value is parsed as YAML.

    Only the first ``=`` separates; whitespace around the key and its dots is ignored; an empty value is
    null.  Raises :class:`ConfigError` for a missing ``=``, an empty key segment or unparsable YAML.
    The key path is not checked against the contract here (that happens when it is applied).
    """
    if not isinstance(text, str):
        raise ConfigError(f"(override): expected a string key.path=value, got {_show(text)}")
    key, sep, raw = text.partition("=")
    label = " ".join(key.split()) or "(override)"
    label = label if label.isprintable() else _show(label)
    if not sep:
        raise ConfigError(f"{label}: expected an override of the form key.path=value, got {_show(text)}")
    keys = tuple(part.strip() for part in key.split("."))
    if not all(keys):
        raise ConfigError(f"{label}: expected an override key path like grid.cells, got {_show(text)}")
    try:
        value = yaml_load(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{label}: expected a YAML value in override {_show(text)}, got invalid YAML "
                          f"{_yaml_problem(exc, raw)}") from None
    except RecursionError:
        raise ConfigError(f"{label}: expected a YAML value in override, got one nested too deeply") from None
    except Exception as exc:
        raise ConfigError(f"{label}: expected a YAML value in override {_show(text)}, got "
                          f"{' '.join(str(exc).split()) or type(exc).__name__}") from None
    return keys, value


def _apply_override(ck: _Checker, data: dict, text: Any) -> dict:
    """Return a copy of ``data`` with one override applied (copy-on-write along its path)."""
    try:
        keys, value = parse_override(text)
    except ConfigError as exc:
        ck.errors.extend(exc.errors)
        return data
    if keys[0] == "sweep" and len(keys) > 1:  # sweep.<key.path>=[values] adds or replaces one swept key
        out = dict(data)
        sweep = out.get("sweep")
        out["sweep"] = {**(sweep if isinstance(sweep, Mapping) else {}), ".".join(keys[1:]): value}
        return out
    return _apply_path(ck, data, keys, value, f" in override {_show(text)}", _show(text))


def _apply_path(ck: _Checker, data: dict, keys: tuple[str, ...], value: Any, suffix: str, label: str) -> dict:
    """``data`` with the key path ``keys`` set to ``value`` (copy-on-write; a mapping merges)."""
    text = label
    schema: Any = _SCHEMA
    for i, key in enumerate(keys):
        here = ".".join(keys[:i])
        if not isinstance(schema, dict):
            ck.errors.append(f"{'.'.join(keys)}: unknown key ({here} is a value, not a block){suffix}")
            return data
        if key not in schema:
            ck.unknown(here, key, schema, suffix)
            return data
        schema = schema[key]
    out = dict(data)
    cur = out
    default: Any = DEFAULTS
    for i, key in enumerate(keys[:-1]):
        default = default.get(key) if isinstance(default, Mapping) else None
        nxt = cur.get(key, _MISSING)
        if nxt is _MISSING or nxt is None:
            nxt = copy.deepcopy(default) if isinstance(default, Mapping) else {}
        elif isinstance(nxt, Mapping):
            nxt = dict(nxt)
        else:
            ck.err(".".join(keys[: i + 1]), f"a mapping (to apply override {text})", nxt)
            return data
        cur[key] = nxt
        cur = nxt
    old = cur.get(keys[-1])
    if isinstance(value, Mapping) and isinstance(old, Mapping):
        value = _merge(old, value, keys)  # a block override merges, like a file over the defaults
    cur[keys[-1]] = value
    return out


# ----------------------------------------------------------------------------------------------------
# Validation: one builder per block
# ----------------------------------------------------------------------------------------------------


def _check_study(ck: _Checker, d: Mapping) -> tuple[str | None, str | None]:
    study = d.get("study", _MISSING)
    ok_study = (isinstance(study, str) and _STUDY_RE.fullmatch(study) is not None
                and set(study) != {"."})
    if not ok_study:
        ck.err("study", "a non-empty name of letters, digits, '_', '.' or '-' (a directory name)", study)
    preset = d.get("preset", _MISSING)
    ok_preset = isinstance(preset, str) and preset.strip() != ""
    if not ok_preset:
        ck.err("preset", "a non-empty string", preset)
    return (study if ok_study else None), (preset if ok_preset else None)


def _check_model(ck: _Checker, v: Any) -> Model | None:
    d = ck.block(v, "model", _SCHEMA["model"])
    if d is None:
        return None
    values = (
        _choice(ck, d, "flow", "model", FLOWS),
        _int(ck, d, "order", "model", choices=ORDERS),
        _choice(ck, d, "limiter", "model", LIMITERS),
        _float(ck, d, "cfl", "model", 0.0, 1.0, hi_open=False),
        _choice(ck, d, "star_state", "model", STAR_STATES),
    )
    mu_acc, tau = DEFAULT_MU_ACC, None
    comp = d.get("compaction", _MISSING)
    if comp is not _MISSING:
        cd = ck.block(comp, "model.compaction", _SCHEMA["model"]["compaction"])
        if cd is None:
            return None
        mu_acc = _float(ck, cd, "mu_acc", "model.compaction", 0.0, lo_open=False)
        tau = _float(ck, cd, "tau", "model.compaction", 0.0, optional=True)
        if mu_acc is None:
            return None
    return None if None in values else Model(*values, mu_acc=mu_acc, tau=tau)


def _check_phase(ck: _Checker, v: Any, path: str) -> Phase | None:
    d = ck.block(v, path, _SCHEMA["materials"]["solid"])
    if d is None:
        return None
    values = (
        _float(ck, d, "gamma", path, 1.0),
        _float(ck, d, "p_inf", path, 0.0, lo_open=False),
        _float(ck, d, "cv", path, 0.0),
        _float(ck, d, "rho", path, 0.0),
    )
    return None if None in values else Phase(*values)


def _check_materials(ck: _Checker, v: Any) -> Materials | None:
    d = ck.block(v, "materials", _SCHEMA["materials"])
    if d is None:
        return None
    solid = _check_phase(ck, d.get("solid", _MISSING), "materials.solid")
    gas = _check_phase(ck, d.get("gas", _MISSING), "materials.gas")
    return None if solid is None or gas is None else Materials(solid, gas)


def _check_configuration_energy(ck: _Checker, v: Any) -> ConfigurationEnergy | None:
    path = "configuration_energy"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    values = (
        _float(ck, d, "A", path, 0.0, lo_open=False),
        _float(ck, d, "m", path, 0.0),
        _float(ck, d, "n", path, 1.0, lo_open=False),
        _float(ck, d, "alpha_s0", path, 0.0, 1.0, lo_open=False),
    )
    return None if None in values else ConfigurationEnergy(*values)


def _check_grid(ck: _Checker, v: Any) -> Grid | None:
    d = ck.block(v, "grid", _SCHEMA["grid"])
    if d is None:
        return None
    length = _float(ck, d, "length", "grid", 0.0)
    cells = _int(ck, d, "cells", "grid", lo=4)
    return None if length is None or cells is None else Grid(length, cells)


def _check_time(ck: _Checker, v: Any) -> Time | None:
    d = ck.block(v, "time", _SCHEMA["time"])
    if d is None:
        return None
    t_end = _float(ck, d, "t_end", "time", 0.0)
    if t_end is None:
        interval = _float(ck, d, "output_interval", "time", 0.0)
    else:
        interval = _float(ck, d, "output_interval", "time", 0.0, t_end, hi_open=False,
                          what=f"a float in (0, time.t_end = {_num(t_end)}]")
    return None if t_end is None or interval is None else Time(t_end, interval)


def _check_state(ck: _Checker, v: Any, path: str, optional: bool) -> State | None | object:
    """A Riemann state; None if invalid, _MISSING if optional and absent/null."""
    if optional and (v is _MISSING or v is None):
        return _MISSING
    d = ck.block(v, path, _SCHEMA["initial"]["left"])
    if d is None:
        return None
    values = (
        _float(ck, d, "alpha_s", path, 0.0, 1.0),
        _float(ck, d, "rho_s", path, 0.0),
        _float(ck, d, "rho_g", path, 0.0),
        _float(ck, d, "u", path),
        _float(ck, d, "p", path, 0.0),
    )
    return None if None in values else State(*values)


def _check_initial(ck: _Checker, v: Any, length: float | None) -> Initial | None:
    path = "initial"
    d = ck.block(v, path, _SCHEMA["initial"])
    if d is None:
        return None
    kind = _choice(ck, d, "type", path, INITIAL_TYPES)
    uniform_optional = kind != "uniform"
    riemann_optional = kind != "riemann"
    ok = kind is not None

    def opt_float(key, lo=None, hi=None, optional=True):
        nonlocal ok
        given = d.get(key) is not None
        x = _float(ck, d, key, path, lo, hi, optional=optional)
        if x is None and (given or not optional):
            ok = False
        return x

    alpha_s = opt_float("alpha_s", 0.0, 1.0, uniform_optional)
    p = opt_float("p", 0.0, None, uniform_optional)
    u = opt_float("u", None, None, uniform_optional)
    rho_s = opt_float("rho_s", 0.0)
    rho_g = opt_float("rho_g", 0.0)

    if length is not None:
        x0 = _float(ck, d, "x0", path, 0.0, length, optional=riemann_optional,
                    what=f"a float strictly inside (0, grid.length = {_num(length)})")
    else:
        x0 = _float(ck, d, "x0", path, optional=riemann_optional)
    if x0 is None and (d.get("x0") is not None or not riemann_optional):
        ok = False

    states = []
    for side in ("left", "right"):
        s = _check_state(ck, d.get(side, _MISSING), f"{path}.{side}", riemann_optional)
        if s is None:
            ok = False
        states.append(None if s is _MISSING else s)
    if not ok:
        return None
    return Initial(kind, alpha_s, p, u, rho_s, rho_g, x0, states[0], states[1])


def _check_side(ck: _Checker, v: Any, path: str) -> Side | None:
    d = ck.block(v, path, _SCHEMA["boundary"]["left"])
    if d is None:
        return None
    kind = _choice(ck, d, "type", path, BOUNDARY_TYPES)
    optional = kind != "piston"
    velocity = _float(ck, d, "velocity", path, optional=optional,
                      what="a float (m/s)" + ("" if optional else ", required for a piston"))
    if kind is None or (velocity is None and (not optional or d.get("velocity") is not None)):
        return None
    return Side(kind, velocity)


def _check_boundary(ck: _Checker, v: Any) -> Boundary | None:
    d = ck.block(v, "boundary", _SCHEMA["boundary"])
    if d is None:
        return None
    left = _check_side(ck, d.get("left", _MISSING), "boundary.left")
    right = _check_side(ck, d.get("right", _MISSING), "boundary.right")
    return None if left is None or right is None else Boundary(left, right)


def _check_hotspot(ck: _Checker, v: Any) -> Hotspot | None:
    path = "hotspot"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    conductivity = _float(ck, d, "conductivity", path, 0.0)
    exponent = _float(ck, d, "profile_exponent", path, 1.0, lo_open=False)
    if d.get("pore_radius") == "grain":
        radius: str | float | None = "grain"
    else:
        radius = _float(ck, d, "pore_radius", path, 0.0,
                        what="a float > 0 (m) or 'grain' (one pore per grain of porosity.field.grain_size)")
    raw = d.get("energy_budget", _MISSING)
    budget: str | float | None
    if isinstance(raw, str) and raw == "auto":
        budget = "auto"
    else:
        budget = _as_float(raw)
        if budget is None or budget <= 0:
            ck.err("hotspot.energy_budget", "'auto' or a float > 0 (J/kg)", raw)
            budget = None
    source = _choice(ck, d, "source", path, HOTSPOT_SOURCES)
    fraction = _float(ck, d, "dissipation_fraction", path, 0.0, 1.0, lo_open=False, hi_open=False)
    values = (conductivity, exponent, radius, budget, source, fraction)
    return None if None in values else Hotspot(*values)


def _check_reaction(ck: _Checker, v: Any) -> Reaction | None:
    path = "reaction"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    values = (
        _float(ck, d, "Z", path, 0.0, lo_open=False),
        _float(ck, d, "T_activation", path, 0.0),
        _choice(ck, d, "prefactor", path, PREFACTORS),
    )
    return None if None in values else Reaction(*values)


def _check_field(ck: _Checker, v: Any, length: float | None) -> Field | None:
    path = "porosity.field"
    d = ck.block(v, path, _SCHEMA["porosity"]["field"])
    if d is None:
        return None
    kind = _choice(ck, d, "type", path, FIELD_TYPES)
    optional = kind == "white_noise" or kind is None
    what = "a float > 0 (m)" + ("" if optional else f", required for type {kind!r}")
    corr = _float(ck, d, "correlation_length", path, 0.0, optional=optional, what=what)
    if kind is None or (corr is None and (not optional or d.get("correlation_length") is not None)):
        return None
    grain = None
    if d.get("grain_size") is not None:
        if length is None:
            grain = _float(ck, d, "grain_size", path, 0.0, what="a float > 0 (m) or null (a per-cell field)")
        else:
            lo = length / MAX_GRAINS
            grain = _float(ck, d, "grain_size", path, lo, length, lo_open=False, hi_open=False,
                           what=f"a float in [grid.length/{MAX_GRAINS} = {_num(lo)}, grid.length = {_num(length)}] "
                                "(m) or null (a per-cell field)")
        if grain is None:
            return None
        if kind == "gaussian" and corr is not None and corr > GAUSSIAN_MAX_LENGTH_RATIO * grain:
            ck.err(f"{path}.grain_size", f"a float >= correlation_length/{_num(GAUSSIAN_MAX_LENGTH_RATIO)} = "
                   f"{_num(corr / GAUSSIAN_MAX_LENGTH_RATIO)} (m) for type 'gaussian'", d.get("grain_size"))
            return None
    return Field(kind, corr, grain)


def _check_porosity(ck: _Checker, v: Any, length: float | None = None) -> Porosity | None | object:
    """Porosity, or _MISSING for a deterministic run (null), or None if invalid."""
    path = "porosity"
    if v is None:
        return _MISSING
    if not isinstance(v, Mapping):
        ck.err(path, "a mapping with keys mean, sigma, field, bounds, or null (deterministic run)", v)
        return None
    d = ck.block(v, path, _SCHEMA[path])
    mean = _float(ck, d, "mean", path, 0.0, 1.0)
    sigma = _float_list(ck, d, "sigma", path, 0.0, lo_open=False)
    field = _check_field(ck, d.get("field", _MISSING), length)
    raw = d.get("bounds", _MISSING)
    mean_text = "porosity.mean" if mean is None else f"porosity.mean = {_num(mean)}"
    what = f"two floats [lo, hi] with 0 < lo < {mean_text} < hi < 1"
    bounds = None
    if isinstance(raw, (list, tuple)) and len(raw) == 2:
        lo, hi = _as_float(raw[0]), _as_float(raw[1])
        if lo is not None and hi is not None and 0.0 < lo < hi < 1.0 and (
                mean is None or lo < mean < hi):
            bounds = (lo, hi)
    if bounds is None:
        ck.err("porosity.bounds", what, raw)
    values = (mean, sigma, field, bounds)
    return None if None in values else Porosity(*values)


def _check_monte_carlo(ck: _Checker, v: Any) -> MonteCarlo | None:
    path = "monte_carlo"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    values = (
        _int(ck, d, "realizations", path, lo=1),
        _int(ck, d, "chunk_size", path, lo=1),
        _int(ck, d, "seed", path, lo=0),
        _float(ck, d, "max_failed_fraction", path, 0.0, 1.0, lo_open=False, hi_open=False),
    )
    return None if None in values else MonteCarlo(*values)


def _check_analysis(ck: _Checker, v: Any, length: float | None, t_end: float | None) -> Analysis | None:
    path = "analysis"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    t_ig = _float_list(ck, d, "T_ig", path, 0.0, lo_open=True, increasing=True)
    ppath = "analysis.probe"
    pd = ck.block(d.get("probe", _MISSING), ppath, _SCHEMA[path]["probe"])
    probe = None
    if pd is not None:
        raw_x = pd.get("x", _MISSING)
        if isinstance(raw_x, str) and raw_x == "auto":
            x: str | float | None = "auto"
        else:
            x = _as_float(raw_x)
            if x is None or (length is not None and not 0.0 <= x <= length):
                what = "'auto' or a float in [0, " + (
                    "grid.length]" if length is None else f"grid.length = {_num(length)}]")
                ck.err("analysis.probe.x", what, raw_x)
                x = None
        if t_end is None:
            t = _float(ck, pd, "t", ppath, 0.0)
        else:
            t = _float(ck, pd, "t", ppath, 0.0, t_end, hi_open=False,
                       what=f"a float in (0, time.t_end = {_num(t_end)}]")
        follow = _bool(ck, pd, "follow_front", ppath)
        window = _float(ck, pd, "front_window", ppath, 0.0, lo_open=False)
        if None not in (x, t, follow, window):
            probe = Probe(x, t, follow, window)
    return None if t_ig is None or probe is None else Analysis(t_ig, probe)


def _check_output(ck: _Checker, v: Any) -> Output | None:
    path = "output"
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    raw = d.get("fields", _MISSING)
    what = "a non-empty list of unique names from " + ", ".join(OUTPUT_FIELDS)
    fields = None
    if isinstance(raw, (list, tuple)) and raw:
        bad = 0
        for i, name in enumerate(raw):
            if not (isinstance(name, str) and name in OUTPUT_FIELDS):
                bad += 1
                if bad > _MAX_ITEM_ERRORS:
                    continue
                hint = ""
                if isinstance(name, str):
                    close = difflib.get_close_matches(name, OUTPUT_FIELDS, n=1, cutoff=0.6)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                ck.err(f"output.fields[{i}]", "one of " + ", ".join(OUTPUT_FIELDS), name, hint)
        if bad > _MAX_ITEM_ERRORS:
            ck.err("output.fields", what, raw, f" ({bad} invalid elements in all)")
        if not bad:
            if len(set(raw)) != len(raw):
                ck.err("output.fields", what, raw, " (duplicates)")
            else:
                fields = tuple(raw)
    else:
        ck.err("output.fields", what, raw)
    dtype = _choice(ck, d, "dtype", path, DTYPES)
    audit = _bool(ck, d, "energy_audit", path)
    return None if fields is None or dtype is None or audit is None else Output(fields, dtype, audit)


def _check_rare_event(ck: _Checker, v: Any) -> RareEvent | None | object:
    """RareEvent, or _MISSING when null (no rare-event study), or None if invalid."""
    path = "rare_event"
    if v is None:
        return _MISSING
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    method = _choice(ck, d, "method", path, RARE_METHODS)
    performance = _choice(ck, d, "performance", path, RARE_PERFORMANCES)
    p0 = _float(ck, d, "p0", path, 0.0, 0.5, hi_open=False)
    n = _int(ck, d, "n_per_level", path, lo=2)
    max_levels = _int(ck, d, "max_levels", path, lo=1)
    seed = None
    if d.get("seed") is not None:
        seed = _int(ck, d, "seed", path, lo=0)
        if seed is None:
            return None
    if p0 is not None and n is not None:
        n_c = p0 * n
        if abs(n_c - round(n_c)) > 1e-9 or round(n_c) < 1 or n % round(n_c):
            ck.err("rare_event.n_per_level", f"an integer n with p0 n a positive integer dividing n "
                   f"(rare_event.p0 = {_num(p0)})", d.get("n_per_level"))
            n = None
    tpath = "rare_event.targets"
    td = ck.block(d.get("targets", _MISSING), tpath, _SCHEMA[path]["targets"])
    t_ig = p_min = None
    if td is not None:
        t_ig = _float_list(ck, td, "T_ig", tpath, 0.0, lo_open=True, increasing=True)
        p_min = _float(ck, td, "p_min", tpath, 0.0, 1.0)
    values = (method, performance, p0, n, max_levels, t_ig, p_min)
    if None in values:
        return None
    return RareEvent(method, performance, p0, n, max_levels, seed, t_ig, p_min)


_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
#: how far into the tails of a normal input its values are checked against the key's range (standard deviations)
NORMAL_CHECK_SDS = 6.0


def _check_distribution(ck: _Checker, v: Any, path: str) -> SensitivityInput | None:
    d = ck.block(v, path, ("distribution", "bounds", "mean", "sd", "group"))
    if d is None:
        return None
    kind = _choice(ck, d, "distribution", path, DISTRIBUTIONS)
    if kind is None:
        return None
    bounds = mean = sd = None
    ok = True
    if kind in ("uniform", "log_uniform", "truncated_normal"):
        raw = d.get("bounds", _MISSING)
        positive = kind == "log_uniform"
        what = f"two floats [lo, hi] with {'0 < ' if positive else ''}lo < hi (SI)"
        if isinstance(raw, (list, tuple)) and len(raw) == 2:
            lo, hi = _as_float(raw[0]), _as_float(raw[1])
            if lo is not None and hi is not None and lo < hi and (lo > 0 or not positive):
                bounds = (lo, hi)
        if bounds is None:
            ck.err(f"{path}.bounds", what, raw)
            ok = False
    elif d.get("bounds") is not None:
        ck.err(f"{path}.bounds", f"no bounds for distribution {kind!r} (use truncated_normal)", d["bounds"])
        ok = False
    if kind in ("normal", "truncated_normal"):
        mean = _float(ck, d, "mean", path)
        sd = _float(ck, d, "sd", path, 0.0)
        ok = ok and mean is not None and sd is not None
    else:
        for key in ("mean", "sd"):
            if d.get(key) is not None:
                ck.err(f"{path}.{key}", f"no {key} for distribution {kind!r}", d[key])
                ok = False
    group = d.get("group")
    if group is not None and not (isinstance(group, str) and _NAME_RE.fullmatch(group)):
        ck.err(f"{path}.group", "a name of letters, digits, '_' or '.'", group)
        ok = False
    return SensitivityInput(kind, bounds, mean, sd, group) if ok else None


def _support_ends(spec: SensitivityInput) -> tuple[float, float]:
    if spec.bounds is not None:
        return spec.bounds
    return spec.mean - NORMAL_CHECK_SDS * spec.sd, spec.mean + NORMAL_CHECK_SDS * spec.sd


def _check_sensitivity(ck: _Checker, d: Mapping, cfg: Config) -> Sensitivity | None:
    """The ``sensitivity`` block: defaults for the optional keys, the inputs and their distributions (each end
    of an input's range must be a valid value of its config key), the quantities and the microstructure."""
    path = "sensitivity"
    raw = d["sensitivity"]
    if ck.block(raw, path, _SCHEMA[path]) is None:
        return None
    if ck.errors:
        return None
    if d.get("sweep") is not None:
        ck.errors.append("sensitivity: expected a study without a sweep block (a sensitivity study runs one point)")
        return None
    b = {**SENSITIVITY_DEFAULTS, **{k: v for k, v in raw.items() if v is not None or k in ("seed", "quantities",
                                                                                       "T_ig")}}
    method = _choice(ck, b, "method", path, SENSITIVITY_METHODS)
    model = _choice(ck, b, "model", path, SENSITIVITY_MODELS)
    n = _int(ck, b, "N", path, lo=2)
    if n is not None and method == "sobol" and (n < 4 or n & (n - 1)):
        ck.err("sensitivity.N", "a power of 2 >= 4 for method 'sobol' (base samples of the Sobol' sequence)", n)
        n = None
    seed = None if b.get("seed") is None else _int(ck, b, "seed", path, lo=0)
    sigma_index = _int(ck, b, "sigma_index", path, lo=0)
    micro = _bool(ck, b, "microstructure", path)
    chunk = _int(ck, b, "chunk_size", path, lo=1)
    conf = _float(ck, b, "confidence", path, 0.0, 1.0)
    resamples = _int(ck, b, "resamples", path, lo=10)
    tol = _float(ck, b, "tolerance", path, 0.0)
    levels = _int(ck, b, "levels", path, lo=2)
    if levels is not None and levels % 2:
        ck.err("sensitivity.levels", "an even integer >= 2 (Morris grid levels)", levels)
        levels = None
    if ck.errors:
        return None
    solver = model == "solver"
    names = SOLVER_QUANTITIES if solver else ANALYTIC_QUANTITIES
    quantities = None
    if b.get("quantities") is not None:
        q = b["quantities"]
        if not (isinstance(q, (list, tuple)) and q and all(isinstance(x, str) and x in names for x in q)
                and len(set(q)) == len(q)):
            ck.err("sensitivity.quantities", f"a non-empty list of unique names from {', '.join(names)} "
                   f"(model {model!r}), or null for all", q)
            return None
        quantities = tuple(q)
    t_ig = None
    if b.get("T_ig") is not None:
        t_ig = _float(ck, b, "T_ig", path, 0.0)
        if t_ig is not None and t_ig not in cfg.analysis.T_ig:
            ck.err("sensitivity.T_ig", f"one of analysis.T_ig = {list(cfg.analysis.T_ig)} (K), or null for the first",
                   b["T_ig"])
            return None
    if solver and cfg.porosity is None:
        ck.errors.append("sensitivity: expected a porosity block with model 'solver' (the microstructure input and "
                         "the front level need it), got porosity: null")
        return None
    if cfg.porosity is not None and sigma_index is not None and sigma_index >= len(cfg.porosity.sigma):
        ck.err("sensitivity.sigma_index", f"an index into porosity.sigma (0..{len(cfg.porosity.sigma) - 1})",
               sigma_index)
        return None
    raw_inputs = b.get("inputs", _MISSING)
    if not isinstance(raw_inputs, Mapping):
        what = "config key paths" if solver else "input names"
        ck.err("sensitivity.inputs", f"a mapping of {what} to distributions", raw_inputs)
        return None
    base = {k: v for k, v in d.items() if k not in ("sensitivity", "sweep")}
    inputs: list[tuple[str, SensitivityInput]] = []
    for key, spec_raw in raw_inputs.items():
        label = f"sensitivity.inputs.{_key_text(key)}"
        if not (isinstance(key, str) and _NAME_RE.fullmatch(key)):
            ck.errors.append(f"{label}: expected a config key path or name, got {_show(key)}")
            continue
        spec = _check_distribution(ck, spec_raw, label)
        if spec is None:
            continue
        if method == "morris" and spec.distribution == "normal":
            ck.err(f"{label}.distribution", "a bounded distribution with method 'morris' (its grid includes the 0 "
                   "and 1 quantiles; use truncated_normal)", spec.distribution)
            continue
        if solver:
            keypath = tuple(key.split("."))
            why = _NOT_INPUTS.get(key) or _NOT_INPUTS.get(keypath[0])
            if why:
                ck.errors.append(f"{label}: cannot be an input ({why})")
                continue
            ok, problem = _leaf(keypath)
            if not ok:
                ck.errors.append(f"{label}: {problem}")
                continue
            for end, value in zip(("lower", "upper"), _support_ends(spec)):
                sub = _Checker()
                _validate(sub, _apply_path(sub, base, keypath, value, "", key))
                if sub.errors:
                    ck.errors.extend(f"{label}: the {end} end of the distribution ({_num(value)}) is not a valid "
                                     f"value: {line}" for line in sub.errors)
                    break
        inputs.append((key, spec))
    if ck.errors:
        return None
    if model == "ishigami" and (len(inputs) != 3 or micro):
        ck.errors.append(f"sensitivity.inputs: expected exactly 3 inputs and microstructure: false with model "
                         f"'ishigami', got {len(inputs)} inputs and microstructure: {str(micro).lower()}")
        return None
    groups = {spec.group or name for name, spec in inputs} | ({"microstructure"} if micro else set())
    if len(groups) < 2:
        ck.errors.append("sensitivity.inputs: expected at least two inputs or groups in all (the microstructure "
                         f"counts as one), got {len(groups)}")
        return None
    if micro and any((spec.group or name) == "microstructure" for name, spec in inputs):
        ck.errors.append("sensitivity.inputs: the name 'microstructure' is the field's group; choose another group name")
        return None
    return Sensitivity(method, model, n, seed, sigma_index, micro, quantities, t_ig, chunk, conf, resamples, tol,
                       levels, tuple(inputs))


def _rmse_map(ck: _Checker, d: Mapping, key: str, path: str, names: tuple[str, ...], hi: float | None):
    """``name -> target RMSE`` (> 0, < hi), null values dropped, in the order of ``names``; None if invalid."""
    p = _join(path, key)
    v = d.get(key, {})
    v = {} if v is None else v
    n_errors = len(ck.errors)
    if ck.block(v, p, dict.fromkeys(names)) is None or len(ck.errors) > n_errors:
        return None
    out = []
    for name in names:
        if v.get(name) is not None:
            x = _float(ck, v, name, p, 0.0, hi, what=f"a target RMSE > 0{'' if hi is None else f' and < {_num(hi)}'} "
                       "(or null: not estimated)")
            if x is None:
                return None
            out.append((name, x))
    return tuple(out)


def _check_mlmc(ck: _Checker, v: Any) -> Mlmc | None | object:
    """Mlmc, or _MISSING when absent or null (no multilevel study), or None if invalid; the keys of
    MLMC_DEFAULTS may be left out."""
    path = "mlmc"
    if v is None or v is _MISSING:
        return _MISSING
    d = ck.block(v, path, _SCHEMA[path])
    if d is None:
        return None
    d = {**MLMC_DEFAULTS, **d}
    n_errors = len(ck.errors)
    p, cells = _fetch(d, "cells", path, False)
    what = "a list of at least 3 integers >= 16, each twice the previous"
    if not (isinstance(cells, (list, tuple)) and len(cells) >= 3 and all(_as_int(c) is not None and c >= 16 for c in cells)
            and all(b == 2 * a for a, b in zip(cells, cells[1:]))):
        ck.err(p, what, cells)
        cells = None
    start = _int(ck, d, "start_levels", path, lo=3)
    if start is not None and cells is not None and start > len(cells):
        ck.err("mlmc.start_levels", f"an integer in 3..{len(cells)} (the levels of mlmc.cells)", start)
    n0 = _int(ck, d, "initial_samples", path, lo=2)
    quantities = _rmse_map(ck, d, "quantities", path, MLMC_QUANTITIES, None)
    exceedance = _rmse_map(ck, d, "exceedance", path, MLMC_EXCEEDANCE, 1.0)
    if quantities is not None and exceedance is not None and not quantities and not exceedance:
        ck.err("mlmc.quantities", "at least one target RMSE in mlmc.quantities or mlmc.exceedance",
               d.get("quantities", _MISSING))
    thresholds = None
    if d.get("thresholds") is not None:
        thresholds = _float_list(ck, d, "thresholds", path, 0.0, lo_open=True, increasing=True)
    spath = "mlmc.smoothing"
    sm = d.get("smoothing")
    sd = ck.block({**MLMC_DEFAULTS["smoothing"], **sm} if isinstance(sm, Mapping) else sm, spath,
                  _SCHEMA[path]["smoothing"])
    width = rate = None
    if sd is not None:
        width = _float(ck, sd, "width", spath, 0.0, lo_open=False, what="a float >= 0 (K; 0: the indicator itself)")
        rate = _float(ck, sd, "rate", spath, 0.0, lo_open=False)
    chunk = _int(ck, d, "chunk_size", path, lo=1)
    rounds = _int(ck, d, "max_rounds", path, lo=1)
    seed = None
    if d.get("seed") is not None:
        seed = _int(ck, d, "seed", path, lo=0)
    if len(ck.errors) > n_errors:
        return None
    return Mlmc(tuple(int(c) for c in cells), start, n0, quantities, exceedance, thresholds, width, rate, chunk,
                rounds, seed)


def _validate(ck: _Checker, d: Mapping) -> Config | None:
    for key in d:
        if not (isinstance(key, str) and key in _SCHEMA):
            ck.unknown("", key, _SCHEMA)
    study, preset = _check_study(ck, d)
    model = _check_model(ck, d.get("model", _MISSING))
    materials = _check_materials(ck, d.get("materials", _MISSING))
    energy = _check_configuration_energy(ck, d.get("configuration_energy", _MISSING))
    grid = _check_grid(ck, d.get("grid", _MISSING))
    time = _check_time(ck, d.get("time", _MISSING))
    length = grid.length if grid is not None else None
    t_end = time.t_end if time is not None else None
    initial = _check_initial(ck, d.get("initial", _MISSING), length)
    boundary = _check_boundary(ck, d.get("boundary", _MISSING))
    hotspot = _check_hotspot(ck, d.get("hotspot", _MISSING))
    reaction = _check_reaction(ck, d.get("reaction", _MISSING))
    porosity = _check_porosity(ck, d.get("porosity", _MISSING), length)
    monte_carlo = _check_monte_carlo(ck, d.get("monte_carlo", _MISSING))
    analysis = _check_analysis(ck, d.get("analysis", _MISSING), length, t_end)
    output = _check_output(ck, d.get("output", _MISSING))
    rare_event = _check_rare_event(ck, d.get("rare_event", _MISSING))
    if hotspot is not None and model is not None and hotspot.source == "dissipation" and model.flow != "finite_rate":
        ck.err("hotspot.source", "'configuration' unless model.flow is 'finite_rate' (the dissipation route takes "
               "the heat from the finite-rate relaxation, docs/energy.md)", hotspot.source)
    if hotspot is not None and output is not None and hotspot.source == "dissipation" and not output.energy_audit:
        ck.err("output.energy_audit", "true when hotspot.source is 'dissipation' (its energy budget is the audit, "
               "docs/energy.md)", output.energy_audit)
    mlmc = _check_mlmc(ck, d.get("mlmc", _MISSING))
    if hotspot is not None and hotspot.pore_radius == "grain" and porosity is not None and (
            porosity is _MISSING or porosity.field.grain_size is None):
        ck.err("hotspot.pore_radius", "a float > 0 (m), or 'grain' with a physical bed (porosity.field.grain_size "
               "set)", "grain")
    if mlmc not in (None, _MISSING) and porosity is not None and (porosity is _MISSING or porosity.field.grain_size is None):
        ck.err("mlmc", "a study with a physical bed (porosity.field.grain_size set): the levels need the same bed "
               "on every grid, and a per-cell field changes with the grid", "a per-cell field" if porosity is not _MISSING
               else "porosity: null")
    if ck.errors:
        return None
    sweep = None
    if d.get("sweep") is not None:
        sweep = _check_sweep(ck, d)
        if sweep is None:
            return None
    parts = (study, preset, model, materials, energy, grid, time, initial, boundary, hotspot,
             reaction, porosity, monte_carlo, analysis, output)
    if any(part is None for part in parts):  # pragma: no cover - every None path records an error
        ck.errors.append("<config>: expected a valid configuration, got an invalid block")
        return None
    cfg = Config(study, preset, model, materials, energy, grid, time, initial, boundary, hotspot,
                 reaction, None if porosity is _MISSING else porosity, monte_carlo, analysis, output,
                 sweep=sweep, rare_event=None if rare_event is _MISSING or rare_event is None else rare_event,
                 mlmc=None if mlmc is _MISSING else mlmc)
    if d.get("sensitivity") is not None:
        sensitivity = _check_sensitivity(ck, d, cfg)
        if sensitivity is None:
            return None
        cfg = dataclasses.replace(cfg, sensitivity=sensitivity)
    return cfg


def _leaf(keys: tuple[str, ...]) -> tuple[bool, str | None]:
    """(is a leaf key path of the contract, error text or None)."""
    schema: Any = _SCHEMA
    for i, key in enumerate(keys):
        if not isinstance(schema, dict):
            return False, f"unknown key ({'.'.join(keys[:i])} is a value, not a block)"
        if key not in schema:
            close = difflib.get_close_matches(key, list(schema), n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}?" if close else "valid keys: " + ", ".join(schema)
            where = ".".join(keys[:i])
            return False, f"unknown key {key!r}{' in ' + where if where else ''} ({hint})"
        schema = schema[key]
    if isinstance(schema, dict):
        return False, "expected a key path to a value, got a block (sweep one of its keys: " + ", ".join(schema) + ")"
    return True, None


def _relabel(errors: list[str], key: str, label: str) -> list[str]:
    """Errors of a config with one swept value: '<key>: msg' -> '<label>: msg', others '<label>: <line>'."""
    out = []
    for line in errors:
        if line.startswith(key + ": "):
            out.append(f"{label}: {line[len(key) + 2:]}")
        else:
            out.append(f"{label}: {line}")
    return out


def _check_sweep(ck: _Checker, d: Mapping) -> Sweep | None:
    """The ``sweep`` block: key paths to lists of values, each value checked by its own key's rules."""
    raw = d["sweep"]
    if not isinstance(raw, Mapping) or not raw:
        ck.err("sweep", "a mapping of config key paths to lists of values (and optionally mode: product | zip)",
               raw)
        return None
    base = {k: v for k, v in d.items() if k != "sweep"}
    mode = raw.get("mode", "product")
    if not (isinstance(mode, str) and mode in SWEEP_MODES):
        ck.err("sweep.mode", "one of " + ", ".join(repr(m) for m in SWEEP_MODES), mode)
    keys, resolved = [], []
    for key, values in raw.items():
        if key == "mode":
            continue
        label = f"sweep.{_key_text(key)}"
        if not isinstance(key, str):
            ck.errors.append(f"{label}: expected a dotted config key path, got {_show(key)}")
            continue
        path = tuple(part.strip() for part in key.split("."))
        key = ".".join(path)
        if key in _UNSWEEPABLE or path[0] in _UNSWEEPABLE:
            ck.errors.append(f"{label}: cannot be swept ({_UNSWEEPABLE.get(key) or _UNSWEEPABLE[path[0]]})")
            continue
        ok, problem = _leaf(path)
        if not ok:
            ck.errors.append(f"{label}: {problem}")
            continue
        if not isinstance(values, (list, tuple)) or not values:
            ck.err(label, "a non-empty list of values", values)
            continue
        out: list[Any] = []
        for i, value in enumerate(values):
            here = f"{label}[{i}]"
            if isinstance(value, (list, tuple, Mapping)) or value is None:
                ck.err(here, "a single value (number, string or true/false)", value)
                continue
            sub = _Checker()
            cfg = _validate(sub, _apply_path(sub, base, path, value, "", key))
            if sub.errors or cfg is None:
                ck.errors.extend(_relabel(sub.errors, key, here))
                continue
            got = _lookup(cfg.to_dict(), path)
            if got in out:
                ck.err(here, f"values distinct from the others in {label}", value, " (a duplicate)")
                continue
            out.append(got)
        if len(out) == len(values):
            keys.append(key)
            resolved.append(tuple(out))
    if ck.errors:
        return None
    if not keys:
        ck.err("sweep", "at least one key path with a list of values", raw)
        return None
    if mode == "zip" and len({len(v) for v in resolved}) > 1:
        lengths = ", ".join(f"{k}: {len(v)}" for k, v in zip(keys, resolved))
        ck.errors.append(f"sweep: expected lists of equal length in zip mode, got {lengths}")
        return None
    sweep = Sweep(mode, tuple(keys), tuple(resolved))
    for n, point in enumerate(sweep.points()):  # combinations can fail where single values do not
        sub = _Checker()
        dd = base
        for key, value in point:
            dd = _apply_path(sub, dd, tuple(key.split(".")), value, "", key)
        if _validate(sub, dd) is None or sub.errors:
            where = ", ".join(f"{k}={_show(v)}" for k, v in point)
            ck.errors.extend(f"sweep: point {n} ({where}): {line}" for line in sub.errors)
    return None if ck.errors else sweep


def _lookup(d: Mapping, path: tuple[str, ...]) -> Any:
    for key in path:
        d = d[key]
    return d


def _validate_or_raise(ck: _Checker, d: Mapping) -> Config:
    cfg = _validate(ck, d)
    if ck.errors or cfg is None:
        raise ConfigError(ck.errors)
    return cfg

# ----------------------------------------------------------------------------------------------------
# Public entry points
# ----------------------------------------------------------------------------------------------------


def _override_list(overrides: Any) -> list[Any]:
    if overrides is None:
        return []
    if isinstance(overrides, (str, bytes)):
        return [overrides]
    try:
        return list(overrides)
    except TypeError:
        raise ConfigError(f"(override): expected a list of key.path=value strings, got {_show(overrides)}") from None


def _resolve(data: Any, overrides: Any, source: str) -> Config:
    if not isinstance(data, Mapping):
        what = "an empty document" if data is None else _show(data)
        raise ConfigError(f"{source}: expected a mapping of config keys at the top level, got {what}")
    ck = _Checker()
    overrides = _override_list(overrides)
    try:
        merged = _merge(copy.deepcopy(DEFAULTS), data)
        for text in overrides:
            merged = _apply_override(ck, merged, text)
        config = _validate(ck, merged)
    except ConfigError:
        raise
    except RecursionError:
        raise ConfigError(f"{source}: expected a configuration, got one nested too deeply") from None
    except Exception as exc:  # pragma: no cover - the contract: nothing but ConfigError escapes
        raise ConfigError(f"{source}: internal error while validating the config: {_show(exc)}") from None
    if ck.errors or config is None:
        raise ConfigError(ck.errors)
    return config


def config_from_dict(d: Mapping[str, Any], overrides: Iterable[str] = ()) -> Config:
    """Build a validated :class:`Config` from a nested mapping (e.g. a parsed YAML file).

    ``d`` overlays :data:`DEFAULTS` (deep merge, see the module docstring), then each override string
    ``"key.path=value"`` is applied in order, then everything is validated.  ``d`` is not modified.

    Raises
    ------
    ConfigError
        Listing every problem found, one line each; never any other exception.
    """
    return _resolve(d, overrides, "<config>")


def load_config(path: str | os.PathLike, overrides: Iterable[str] = ()) -> Config:
    """Read, merge over the defaults, override and validate the YAML config file at ``path``.

    Raises
    ------
    ConfigError
        For an unreadable, undecodable or invalid-YAML file, a top level that is not a mapping, bad
        overrides, or invalid values (all of them, one line each); never any other exception.
    """
    name, data = _read_file(path)
    return _resolve(data, overrides, name)


def default_config() -> Config:
    """The default (paper) configuration as a :class:`Config`."""
    return config_from_dict({})

