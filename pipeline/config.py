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
4. **Validate** every key against its row of the key table :data:`KEYS` (kind, bounds, choices, unit, default and
   the text of its error line; design.md section 3 shows the table), then the rules between keys, and build a
   frozen :class:`Config`.  All problems are collected and reported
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
    "Shell",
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
#: every flow model of the contract (physics.md 1): F0, F1 (in the contract, refused by every run), F2
FLOWS = ("kapila", "kapila_configuration", "finite_rate")
#: the flows the mesh-convergence study compares (F0 and F2, docs/finite_rate.md; pipeline/convergence.py)
CONVERGENCE_FLOWS = ("kapila", "finite_rate")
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
#: pore-surface temperature models: the algebraic closure of physics.md 5.6, or the heat equation in the pore's
#: solid shell with its thermal-runaway criterion (docs/hotspot_shell.md; solver/state.py HOTSPOT_MODELS)
HOTSPOT_MODELS = ("closure", "shell")
DTYPES = ("float32", "float64")
RARE_METHODS = ("subset",)
#: the performance functions of subset simulation (physics.md 6.5; pipeline/rare_study.py records both)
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
#: units of the MLMC quantities (their target RMSEs have the same)
_MLMC_UNITS = {"peak_T_ps": "K", "front_probe": "K", "mean_rate_spacetime": "s-1", "mean_time_above": "s"}
SWEEP_MODES = ("product", "zip")

# ----------------------------------------------------------------------------------------------------
# The key table: one row per key of the contract (design.md section 3, generated from it).
# ----------------------------------------------------------------------------------------------------


class _NoDefault:
    def __repr__(self) -> str:
        return "NO_DEFAULT"


#: the default of a key that has none (a required key, or one that the type of its block selects)
NO_DEFAULT: Any = _NoDefault()


@dataclass(frozen=True)
class Within:
    """Bounds of a key relative to another, already checked key ``key`` (its value ``ref``): ``lo``/``hi`` are
    multiples of ref (None: no bound), ``text`` the expected text with ``{ref}``, ``{lo}``, ``{hi}``.  An
    ``interval`` key must contain ref instead.  While ``key`` is invalid, the row's own bounds and text apply."""

    key: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = True
    text: str = ""


@dataclass(frozen=True)
class Key:
    """One key of the contract: its dotted ``path`` (``*`` stands for any name), ``kind``, SI ``unit`` (CF
    spelling; "1" for numbers without a unit and for non-numbers), ``default`` (the value in configs/paper.yaml,
    or for the keys of an optional block the value a study may leave out; :data:`NO_DEFAULT` if none) and
    ``expected``, the one-line text of its error ``<path>: expected <expected>, got <given>`` (derived from the
    kind, bounds and choices when not given).

    Kinds: ``block`` (a mapping of the rows below it), ``float``, ``int``, ``bool``, ``choice`` (a string of
    ``choices``), ``name`` (a string matching ``pattern``), ``floats`` (a non-empty list of floats within the
    bounds), ``ints`` (a list of at least ``min_len`` integers >= lo, each twice the previous), ``names`` (a
    non-empty list of distinct ``choices``), ``interval`` (two floats lo < hi strictly within the bounds),
    ``sweep`` and ``inputs`` (mappings checked by their own functions).  Bounds: ``lo``/``hi`` with their
    openness; an integer's ``lo`` is always included.

    Modifiers: ``null``: null or absent is allowed (the key is optional; for a block: no such block);
    ``required_if``: (sibling key, values): required when the sibling has one of the values, else optional
    (``required_text`` is added to the expected text when required, formatted with the sibling's value);
    ``words``: strings accepted besides a number; ``within``: bounds relative to another key; ``after``: sibling
    keys that must be valid for this one to be checked; ``increasing``: a strictly increasing list;
    ``promote``: a scalar is a one-element list; ``per_item``: one error line per invalid element (else one
    line for the list); ``rule``: (predicate, expected text) checked after the bounds.  Block rows: ``typed``:
    a ``type`` key selects the other keys (a file block of another type replaces the default block);
    ``fill``: ``absent`` (a key left out takes its row's default) or ``absent_or_null`` (so does a null key).
    """

    path: str
    kind: str
    unit: str = "1"
    default: Any = NO_DEFAULT
    expected: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = True
    choices: tuple = ()
    null: bool = False
    required_if: tuple[str, tuple[str, ...]] | None = None
    required_text: str = ""
    words: tuple[str, ...] = ()
    within: Within | None = None
    after: tuple[str, ...] = ()
    increasing: bool = False
    promote: bool = True
    per_item: bool = True
    min_len: int = 1
    pattern: str = ""
    rule: tuple[Any, str] | None = None
    typed: bool = False
    fill: str = ""

    def __post_init__(self) -> None:
        if not self.expected and self.kind != "block":  # a block's text names its keys: set below the table
            object.__setattr__(self, "expected", _expected_text(self))

    @property
    def name(self) -> str:
        """The last part of the path (the key in its block)."""
        return self.path.rsplit(".", 1)[-1]

    @property
    def parent(self) -> str:
        return self.path.rsplit(".", 1)[0] if "." in self.path else ""


def _expected_text(row: Key) -> str:
    """The expected text of a row from its kind, bounds and choices (rows with other wording give it)."""
    if row.kind == "float":
        return _range_text("a float", row.lo, row.hi, row.lo_open, row.hi_open)
    if row.kind == "int":
        if row.choices:
            return "one of " + ", ".join(str(c) for c in row.choices) + " (an integer)"
        return _range_text("an integer", row.lo, None, False, True)
    if row.kind == "choice":
        return "one of " + ", ".join(repr(c) for c in row.choices)
    if row.kind == "bool":
        return "true or false"
    if row.kind == "floats":
        text = f"a non-empty list of floats {'>' if row.lo_open else '>='} {_num(row.lo)}"
        return text + (", strictly increasing" if row.increasing else "")
    raise ValueError(f"{row.path}: a row of kind {row.kind!r} needs its expected text")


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


_B, _F, _I = "block", "float", "int"
_RMSE = "a target RMSE > 0 (or null: not estimated)"
_STUDY_PATTERN = r"(?!\.+\Z)[A-Za-z0-9_.-]+"  # a directory name, not only dots
_NAME_PATTERN = r"[A-Za-z_][A-Za-z0-9_.]*"


def _phase(side: str, gamma: float, p_inf: float, cv: float, rho: float) -> tuple[Key, ...]:
    p = f"materials.{side}"
    return (Key(p, _B),
            Key(f"{p}.gamma", _F, "1", gamma, lo=1.0),
            Key(f"{p}.p_inf", _F, "Pa", p_inf, lo=0.0, lo_open=False),
            Key(f"{p}.cv", _F, "J kg-1 K-1", cv, lo=0.0),
            Key(f"{p}.rho", _F, "kg m-3", rho, lo=0.0))


def _state(side: str) -> tuple[Key, ...]:
    p = f"initial.{side}"
    return (Key(p, _B, required_if=("type", ("riemann",))),
            Key(f"{p}.alpha_s", _F, "1", lo=0.0, hi=1.0),
            Key(f"{p}.rho_s", _F, "kg m-3", lo=0.0),
            Key(f"{p}.rho_g", _F, "kg m-3", lo=0.0),
            Key(f"{p}.u", _F, "m s-1"),
            Key(f"{p}.p", _F, "Pa", lo=0.0))


def _side(side: str, kind: str, velocity: Any) -> tuple[Key, ...]:
    p = f"boundary.{side}"
    return (Key(p, _B, typed=True),
            Key(f"{p}.type", "choice", "1", kind, choices=BOUNDARY_TYPES),
            Key(f"{p}.velocity", _F, "m s-1", velocity, expected="a float (m/s)",
                required_if=("type", ("piston",)), required_text=", required for a piston"))


#: The key table, in contract order (the order of configs/paper.yaml, of the "valid keys" of an unknown-key
#: error and of the checks).  The ``convergence`` block belongs to a convergence study file
#: (pipeline/convergence.py ``load_study``), not to a study config.
KEYS: tuple[Key, ...] = (
    Key("study", "name", "1", "paper", pattern=_STUDY_PATTERN,
        expected="a non-empty name of letters, digits, '_', '.' or '-' (a directory name)"),
    Key("preset", "name", "1", "paper", pattern=r"(?s).*\S.*", expected="a non-empty string"),
    Key("model", _B),
    Key("model.flow", "choice", "1", "kapila", choices=FLOWS),
    Key("model.order", _I, "1", 2, choices=ORDERS),
    Key("model.limiter", "choice", "1", "minmod", choices=LIMITERS),
    Key("model.cfl", _F, "1", 0.5, lo=0.0, hi=1.0, hi_open=False),
    Key("model.star_state", "choice", "1", "isentrope", choices=STAR_STATES),
    Key("model.rest_tolerance", _F, "1", 1.0e-10, lo=0.0, lo_open=False),
    Key("model.compaction", _B),
    Key("model.compaction.mu_acc", _F, "1", 0.3, lo=0.0, lo_open=False),
    Key("model.compaction.tau", _F, "s", None, lo=0.0, null=True),
    Key("materials", _B),
    *_phase("solid", 5.5, 3.1139e9, 1212.1, 1903.0),
    *_phase("gas", 1.4, 0.0, 718.0, 1.1606),
    Key("configuration_energy", _B),
    Key("configuration_energy.A", _F, "J kg-1", 3.0e4, lo=0.0, lo_open=False),
    Key("configuration_energy.m", _F, "1", 1.01, lo=0.0),
    Key("configuration_energy.n", _F, "1", 1.4, lo=1.0, lo_open=False),
    Key("configuration_energy.alpha_s0", _F, "1", 0.5, lo=0.0, hi=1.0, lo_open=False),
    Key("grid", _B),
    Key("grid.length", _F, "m", 0.016, lo=0.0),
    Key("grid.cells", _I, "1", 200, lo=4),
    Key("time", _B),
    Key("time.t_end", _F, "s", 34.0e-6, lo=0.0),
    Key("time.output_interval", _F, "s", 0.2e-6, lo=0.0,
        within=Within("time.t_end", 0.0, 1.0, hi_open=False, text="a float in (0, time.t_end = {ref}]")),
    Key("initial", _B, typed=True),
    Key("initial.type", "choice", "1", "uniform", choices=INITIAL_TYPES),
    Key("initial.alpha_s", _F, "1", 0.8, lo=0.0, hi=1.0, required_if=("type", ("uniform",))),
    Key("initial.p", _F, "Pa", 1.0e5, lo=0.0, required_if=("type", ("uniform",))),
    Key("initial.u", _F, "m s-1", 0.0, required_if=("type", ("uniform",))),
    Key("initial.rho_s", _F, "kg m-3", None, lo=0.0, null=True),
    Key("initial.rho_g", _F, "kg m-3", None, lo=0.0, null=True),
    Key("initial.x0", _F, "m", required_if=("type", ("riemann",)),
        within=Within("grid.length", 0.0, 1.0, text="a float strictly inside (0, grid.length = {ref})")),
    *_state("left"),
    *_state("right"),
    Key("boundary", _B),
    *_side("left", "piston", 60.0),
    *_side("right", "wall", NO_DEFAULT),
    Key("hotspot", _B),
    Key("hotspot.conductivity", _F, "W m-1 K-1", 0.4538, lo=0.0),
    Key("hotspot.profile_exponent", _F, "1", 5, lo=1.0, lo_open=False),
    Key("hotspot.pore_radius", _F, "m", 7.0e-6, lo=0.0, words=("grain",),
        expected="a float > 0 (m) or 'grain' (one pore per grain of porosity.field.grain_size)"),
    Key("hotspot.energy_budget", _F, "J kg-1", "auto", lo=0.0, words=("auto",),
        expected="'auto' or a float > 0 (J/kg)"),
    Key("hotspot.source", "choice", "1", "configuration", choices=HOTSPOT_SOURCES),
    Key("hotspot.dissipation_fraction", _F, "1", 1.0, lo=0.0, hi=1.0, lo_open=False, hi_open=False),
    Key("hotspot.model", "choice", "1", "closure", choices=HOTSPOT_MODELS),
    Key("hotspot.shell", _B),
    Key("hotspot.shell.nodes", _I, "1", 16, lo=3),
    Key("hotspot.shell.stretch", _F, "1", 6.0, lo=0.0),
    Key("reaction", _B),
    Key("reaction.Z", _F, "s-1", 5.0e19, lo=0.0, lo_open=False),
    Key("reaction.T_activation", _F, "K", 2.65e4, lo=0.0),
    Key("reaction.prefactor", "choice", "1", "gas_mass_fraction", choices=PREFACTORS),
    Key("reaction.heat", _F, "J kg-1", 5.68e6, lo=0.0, lo_open=False,
        expected="a float >= 0 (J/kg; HMX's heat of explosion 5.68e6, docs/hotspot_shell.md 2.3)"),
    Key("porosity", _B, null=True,
        expected="a mapping with keys mean, sigma, field, bounds, or null (deterministic run)"),
    Key("porosity.mean", _F, "1", 0.8, lo=0.0, hi=1.0),
    Key("porosity.sigma", "floats", "1", [0.01, 0.02, 0.03, 0.04, 0.05], lo=0.0, lo_open=False),
    Key("porosity.field", _B, typed=True),
    Key("porosity.field.type", "choice", "1", "white_noise", choices=FIELD_TYPES),
    Key("porosity.field.correlation_length", _F, "m", lo=0.0, expected="a float > 0 (m)",
        required_if=("type", ("exponential", "gaussian")), required_text=", required for type {type!r}"),
    Key("porosity.field.grain_size", _F, "m", lo=0.0, null=True, after=("type", "correlation_length"),
        expected="a float > 0 (m) or null (a per-cell field)",
        within=Within("grid.length", 1.0 / MAX_GRAINS, 1.0, lo_open=False, hi_open=False,
                      text=f"a float in [grid.length/{MAX_GRAINS} = {{lo}}, grid.length = {{ref}}] (m) or null "
                           "(a per-cell field)")),
    Key("porosity.bounds", "interval", "1", [0.55, 0.99], lo=0.0, hi=1.0,
        expected="two floats [lo, hi] with 0 < lo < porosity.mean < hi < 1",
        within=Within("porosity.mean", text="two floats [lo, hi] with 0 < lo < porosity.mean = {ref} < hi < 1")),
    Key("monte_carlo", _B),
    Key("monte_carlo.realizations", _I, "1", 600, lo=1),
    Key("monte_carlo.chunk_size", _I, "1", 150, lo=1),
    Key("monte_carlo.seed", _I, "1", 20190624, lo=0),
    Key("monte_carlo.max_failed_fraction", _F, "1", 0.05, lo=0.0, hi=1.0, lo_open=False, hi_open=False),
    Key("analysis", _B),
    Key("analysis.T_ig", "floats", "K", [600.0, 650.0, 700.0, 750.0], lo=0.0, increasing=True),
    Key("analysis.probe", _B),
    Key("analysis.probe.x", _F, "m", "auto", words=("auto",), expected="'auto' or a float in [0, grid.length]",
        within=Within("grid.length", 0.0, 1.0, lo_open=False, hi_open=False,
                      text="'auto' or a float in [0, grid.length = {ref}]")),
    Key("analysis.probe.t", _F, "s", 20.2e-6, lo=0.0,
        within=Within("time.t_end", 0.0, 1.0, hi_open=False, text="a float in (0, time.t_end = {ref}]")),
    Key("analysis.probe.follow_front", "bool", "1", True),
    Key("analysis.probe.front_window", _F, "m", 1.6e-4, lo=0.0, lo_open=False),
    Key("analysis.material_frame", "bool", "1", False),
    Key("output", _B),
    Key("output.fields", "names", "1", ["alpha_s", "p", "T_ps", "rate"], choices=OUTPUT_FIELDS,
        expected="a non-empty list of unique names from " + ", ".join(OUTPUT_FIELDS)),
    Key("output.dtype", "choice", "1", "float32", choices=DTYPES),
    Key("output.energy_audit", "bool", "1", False),
    Key("sweep", "sweep", "1", null=True,
        expected="a mapping of config key paths to lists of values (and optionally mode: product | zip)"),
    Key("rare_event", _B, null=True),
    Key("rare_event.method", "choice", "1", "subset", choices=RARE_METHODS),
    Key("rare_event.performance", "choice", "1", "T_ps_max", choices=RARE_PERFORMANCES),
    Key("rare_event.p0", _F, "1", 0.1, lo=0.0, hi=0.5, hi_open=False),
    Key("rare_event.n_per_level", _I, "1", 1000, lo=2),
    Key("rare_event.max_levels", _I, "1", 10, lo=1),
    Key("rare_event.seed", _I, "1", None, lo=0, null=True),
    Key("rare_event.targets", _B, after=("seed",)),
    Key("rare_event.targets.T_ig", "floats", "K", [
        600.0, 625.0, 650.0, 675.0, 700.0, 725.0, 750.0, 775.0, 800.0, 825.0, 850.0, 875.0, 900.0, 925.0, 950.0,
        975.0, 1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0, 1900.0, 2000.0, 2250.0,
        2500.0, 2750.0, 3000.0, 3250.0, 3500.0, 3750.0, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0],
        lo=0.0, increasing=True),
    Key("rare_event.targets.p_min", _F, "1", 1.0e-7, lo=0.0, hi=1.0),
    # global sensitivity analysis (docs/sensitivity.md); absent or null = none; checked after the rest
    Key("sensitivity", _B, null=True, fill="absent_or_null"),
    Key("sensitivity.method", "choice", "1", "sobol", choices=SENSITIVITY_METHODS),
    Key("sensitivity.model", "choice", "1", "solver", choices=SENSITIVITY_MODELS),
    Key("sensitivity.N", _I, "1", 64, lo=2),
    Key("sensitivity.seed", _I, "1", None, lo=0, null=True),
    Key("sensitivity.sigma_index", _I, "1", 0, lo=0),
    Key("sensitivity.microstructure", "bool", "1", True),
    Key("sensitivity.quantities", "names", "1", None, null=True, choices=SOLVER_QUANTITIES + ANALYTIC_QUANTITIES,
        expected="a non-empty list of unique names from the model's quantities, or null for all"),
    Key("sensitivity.T_ig", _F, "K", None, lo=0.0, null=True),
    Key("sensitivity.chunk_size", _I, "1", 8, lo=1),
    Key("sensitivity.confidence", _F, "1", 0.95, lo=0.0, hi=1.0),
    Key("sensitivity.resamples", _I, "1", 1000, lo=10),
    Key("sensitivity.tolerance", _F, "1", 0.05, lo=0.0),
    Key("sensitivity.levels", _I, "1", 4, lo=2,
        rule=(lambda n: n % 2 == 0, "an even integer >= 2 (Morris grid levels)")),
    Key("sensitivity.inputs", "inputs", "1", expected="a mapping of config key paths to distributions"),
    Key("sensitivity.inputs.*", _B),
    Key("sensitivity.inputs.*.distribution", "choice", "1", choices=DISTRIBUTIONS),
    Key("sensitivity.inputs.*.bounds", "interval", "SI (the input's)",
        expected="two floats [lo, hi] with lo < hi (SI)"),
    Key("sensitivity.inputs.*.mean", _F, "SI (the input's)"),
    Key("sensitivity.inputs.*.sd", _F, "SI (the input's)", lo=0.0),
    Key("sensitivity.inputs.*.group", "name", "1", null=True, pattern=_NAME_PATTERN,
        expected="a name of letters, digits, '_' or '.'"),
    # multilevel Monte Carlo over grids (pipeline/mlmc.py, mlmc_runs.py); absent or null = none
    Key("mlmc", _B, null=True, fill="absent"),
    Key("mlmc.cells", "ints", "1", lo=16, min_len=3,
        expected="a list of at least 3 integers >= 16, each twice the previous"),
    Key("mlmc.start_levels", _I, "1", 3, lo=3),
    Key("mlmc.initial_samples", _I, "1", 20, lo=2),
    Key("mlmc.thresholds", "floats", "K", None, lo=0.0, increasing=True, null=True),
    Key("mlmc.chunk_size", _I, "1", 20, lo=1),
    Key("mlmc.max_rounds", _I, "1", 6, lo=1),
    Key("mlmc.seed", _I, "1", None, lo=0, null=True),
    Key("mlmc.quantities", _B, null=True),
    *(Key(f"mlmc.quantities.{q}", _F, _MLMC_UNITS[q], lo=0.0, null=True, expected=_RMSE) for q in MLMC_QUANTITIES),
    Key("mlmc.exceedance", _B, null=True),
    *(Key(f"mlmc.exceedance.{q}", _F, "1", lo=0.0, hi=1.0, null=True,
          expected="a target RMSE > 0 and < 1 (or null: not estimated)") for q in MLMC_EXCEEDANCE),
    Key("mlmc.smoothing", _B, fill="absent"),
    Key("mlmc.smoothing.width", _F, "K", 20.0, lo=0.0, lo_open=False,
        expected="a float >= 0 (K; 0: the indicator itself)"),
    Key("mlmc.smoothing.rate", _F, "1", 1.0, lo=0.0, lo_open=False),
    # the block of a convergence study file (pipeline/convergence.py, docs/finite_rate.md); not a study key
    Key("convergence", _B, fill="absent"),
    Key("convergence.cells", "ints", "1", [200, 400, 800, 1600], lo=16,
        expected="a list of integers >= 16, each twice the previous"),
    Key("convergence.rate_factors", "floats", "1", [1.0 / 3.0, 1.0, 3.0], lo=0.0, promote=False, per_item=False),
    Key("convergence.cfl_factor", _F, "1", 0.5, lo=0.0),
    Key("convergence.mc_cells", "ints", "1", [200, 400, 800], lo=16,
        expected="a list of integers >= 16, each twice the previous"),
    Key("convergence.mc_sigma", "floats", "1", [0.01, 0.03], lo=0.0, promote=False, per_item=False),
    Key("convergence.mc_realizations", _I, "1", 200, lo=1),
    Key("convergence.mc_flows", "names", "1", ["kapila", "finite_rate"], choices=CONVERGENCE_FLOWS, per_item=False,
        expected="a non-empty list of distinct flows from " + ", ".join(CONVERGENCE_FLOWS)),
    # the pore-shell part (docs/hotspot_shell.md 8): F2 at the configured rate with hotspot.model: shell on every
    # grid of ``cells`` and at every radial resolution of ``shell_nodes`` (null: no shell part)
    Key("convergence.shell_nodes", "ints", "1", None, lo=3, null=True,
        expected="a list of integers >= 3, each twice the previous (or null: no shell part)"),
    Key("convergence.shell_cells", "ints", "1", None, lo=16, null=True,
        expected="a list of integers >= 16, each twice the previous (or null: the grids of convergence.cells)"),
    Key("convergence.shell_velocities", "floats", "m s-1", None, lo=0.0, promote=False, per_item=False, null=True,
        expected="a list of piston velocities > 0 (m/s; null: the study's boundary.left.velocity)"),
    Key("convergence.deterministic", "bool", "1", True),
)

#: rows by path; the rows of each block in order
KEY_ROWS: dict[str, Key] = {row.path: row for row in KEYS}
_CHILDREN: dict[str, tuple[Key, ...]] = {}
for _row in KEYS:
    _CHILDREN.setdefault(_row.parent, ())
    _CHILDREN[_row.parent] += (_row,)
    if _row.kind == "block" and not _row.expected:
        object.__setattr__(_row, "expected", "a mapping with keys " + ", ".join(
            r.name for r in KEYS if r.parent == _row.path))
del _row
_NAMES = {path: tuple(row.name for row in rows) for path, rows in _CHILDREN.items()}
#: top-level blocks that are not study keys (the blocks of other files that hold a study)
_OTHER_FILES = ("convergence",)


def _block_defaults(path: str) -> dict[str, Any]:
    """The defaults of the keys of a block (nested for its sub-blocks), for the keys that have one."""
    out: dict[str, Any] = {}
    for row in _CHILDREN.get(path, ()):
        if row.kind == "block" and row.default is NO_DEFAULT and _CHILDREN.get(row.path):
            sub = _block_defaults(row.path)
            if sub:
                out[row.name] = sub
        elif row.default is not NO_DEFAULT:
            out[row.name] = copy.deepcopy(row.default)
    return out


def _schema(path: str) -> dict[str, Any]:
    return {row.name: (_schema(row.path) if row.kind == "block" else None)
            for row in _CHILDREN.get(path, ()) if row.name != "*"}


# Every valid key path: a dict is a block, None a leaf.  Derived from the table; used for unknown-key
# detection and for checking override paths.
_SCHEMA: dict[str, Any] = {k: v for k, v in _schema("").items() if k not in _OTHER_FILES}
# Blocks whose ``type`` selects which other keys matter: a file block with a different type replaces the
# default block instead of being merged into it.
_TYPED_BLOCKS = {tuple(row.path.split(".")) for row in KEYS if row.typed}
#: Values of the optional keys of a ``sensitivity`` block (the block itself is absent from the defaults).
SENSITIVITY_DEFAULTS = _block_defaults("sensitivity")
#: Defaults of the keys of an ``mlmc`` block that a study may leave out (the block itself is optional).
MLMC_DEFAULTS = _block_defaults("mlmc")
#: Defaults of the keys of the ``convergence`` block of a convergence study (pipeline/convergence.py).
CONVERGENCE_DEFAULTS = _block_defaults("convergence")


def key_unit(path: str) -> str:
    """The SI unit (CF spelling) of the key at the dotted ``path``; "1" for keys without one."""
    row = KEY_ROWS.get(path)
    return "1" if row is None else row.unit


#: Key paths (or their first part) that are not model inputs of a sensitivity study.
_NOT_INPUTS = {"study": "it names the output directory", "preset": "it is a label",
               "sweep": "a sensitivity study runs one point", "sensitivity": "it describes the study itself",
               "rare_event": "it is another study", "monte_carlo": "the samples are the sensitivity design's",
               "output": "it changes no quantity", "grid.cells": "the microstructure has one normal per cell"}
#: Key paths a sweep may not vary: the output directory, and sigma (always the inner sweep).
_UNSWEEPABLE = {"study": "it names the output directory",
                "porosity.sigma": "sigma is always the inner sweep; list it in porosity.sigma",
                "sweep": "a sweep cannot sweep itself",
                "sensitivity": "a sensitivity study runs one point",
                "hotspot.model": "the two models write different variables and products; run one study per model",
                "analysis.material_frame": "it adds variables and products; the points of a sweep have the same"}


def _markdown_default(value: Any) -> str:
    """A default as short YAML text (long lists elided)."""
    if value is NO_DEFAULT:
        return ""
    if isinstance(value, list):
        items = [_markdown_default(v) for v in value]
        return "[" + ", ".join(items if len(items) <= 6 else items[:3] + ["...", items[-1]]) + "]"
    if value is None or isinstance(value, bool):
        return {None: "null", True: "true", False: "false"}[value]
    if isinstance(value, float) and value != 0 and not 1e-3 <= abs(value) < 1e6:
        return f"{value:.6g}"
    return str(value)


def _markdown_expected(row: Key) -> str:
    text = row.expected
    if row.within is not None:
        text = re.sub(r" = \{(ref|lo|hi)\}", "", row.within.text)
    if row.required_if is not None:
        sibling, values = row.required_if
        text += f"; required when {sibling} is " + " or ".join(repr(v) for v in values)
    if row.null:
        text += "; may be null"
    if row.rule is not None:
        text += f"; {row.rule[1]}"
    return text


def key_table_markdown() -> str:
    """The key table as a Markdown table (docs/design.md section 3 holds it between ``<!-- keys:begin -->`` and
    ``<!-- keys:end -->``; tests/test_config.py checks that they are equal)."""
    lines = ["| key | kind | unit | default | expected |", "| --- | --- | --- | --- | --- |"]
    for row in KEYS:
        unit = "" if row.kind == "block" else row.unit
        cells = [f"`{row.path}`", row.kind, unit, _markdown_default(row.default), _markdown_expected(row)]
        cells = [c.replace("|", "\\|") for c in cells]
        cells[3] = f"`{cells[3]}`" if cells[3] else ""
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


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


# ----------------------------------------------------------------------------------------------------
# The generic check of one key against its row of the table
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


def _in_range(x: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (x <= lo if lo_open else x < lo):
        return False
    if hi is not None and (x >= hi if hi_open else x > hi):
        return False
    return True


_BAD = object()  # the value of an invalid key (its error is recorded)


def _bounds(row: Key, ctx: Mapping[str, Any]) -> tuple[Any, Any, bool, bool, float | None, str]:
    """(lo, hi, lo_open, hi_open, ref, expected text) of a row: its own, or relative to ``row.within`` once
    that key is valid."""
    w = row.within
    if w is None:
        return row.lo, row.hi, row.lo_open, row.hi_open, None, row.expected
    ref = ctx.get(w.key)
    if ref is None or ref is _BAD or isinstance(ref, str) or ctx.get(w.key.rsplit(".", 1)[0]) is _BAD:
        return row.lo, row.hi, row.lo_open, row.hi_open, None, row.expected
    if row.kind == "interval":
        return row.lo, row.hi, row.lo_open, row.hi_open, ref, w.text.format(ref=_num(ref))
    lo = None if w.lo is None else w.lo * ref
    hi = None if w.hi is None else w.hi * ref
    text = w.text.format(ref=_num(ref), lo="" if lo is None else _num(lo), hi="" if hi is None else _num(hi))
    return lo, hi, w.lo_open, w.hi_open, ref, text


def _check_key(ck: _Checker, row: Key, d: Mapping, p: str, ctx: dict[str, Any], fill: str = "") -> Any:
    """Check the key of ``row`` in the block mapping ``d``, named ``p`` in error lines.

    Returns the converted value (a built block for the blocks of :data:`_BUILD`), None when the key is absent
    and optional (or not checked, see ``Key.after``), or :data:`_BAD` when invalid (its error recorded).
    ``ctx`` maps the key paths checked so far to their results (for ``within``, ``required_if`` and ``after``);
    ``fill`` is the enclosing block's.
    """
    v = d.get(row.name, _MISSING)
    if fill and (v is _MISSING or (v is None and fill == "absent_or_null")):
        if row.default is not NO_DEFAULT:
            v = copy.deepcopy(row.default)
        elif row.kind == "block":
            v = {}
        else:
            v = _MISSING
    parent = row.parent + "." if row.parent else ""
    if row.after and any(ctx.get(parent + key) is _BAD for key in row.after):
        ctx[row.path] = None
        return None
    required = not row.null
    suffix = ""
    if row.required_if is not None:
        sibling, values = row.required_if
        value = ctx.get(parent + sibling)
        required = isinstance(value, str) and value in values
        if required and row.required_text:
            suffix = row.required_text.format(**{sibling: value})
    if not required and v is None:
        v = _MISSING
    if v is _MISSING:
        if required:
            ck.err(p, _bounds(row, ctx)[5] + suffix, v)
        ctx[row.path] = _BAD if required else None
        return ctx[row.path]
    if row.kind == "block":
        result = _check_block(ck, row, v, p, ctx)
    elif row.kind in ("sweep", "inputs"):  # checked by _check_sweep, _check_sensitivity
        result = v
    else:
        result = _value(ck, row, p, v, ctx, suffix)
    ctx[row.path] = result
    return result


def _check_block(ck: _Checker, row: Key, v: Any, p: str, ctx: dict[str, Any], walk: bool = True) -> Any:
    """A block: a mapping with only the keys of the rows below ``row``; with ``walk``, each of them checked
    (then the block's rule of :data:`_RULES`, and its dataclass of :data:`_BUILD`).  The values by key, or the
    built block, or :data:`_BAD`."""
    if not isinstance(v, Mapping):
        ck.err(p, row.expected, v)
        return _BAD
    children = _CHILDREN.get(row.path, ())
    names = _NAMES[row.path]
    for key in v:
        if not (isinstance(key, str) and key in names):
            ck.unknown(p, key, names)
    if not walk:
        return v
    out: dict[str, Any] = {}
    rules = _RULES.get(row.path, ())
    ok = True
    for child in children:
        out[child.name] = _check_key(ck, child, v, _join(p, child.name), ctx, row.fill)
        for anchor, rule in rules:
            if anchor == child.name:
                ok = rule(ck, out, v, p) and ok
    if not ok or any(value is _BAD for value in out.values()):
        return _BAD
    build = _BUILD.get(row.path)
    return out if build is None else build(out)


def _value(ck: _Checker, row: Key, p: str, v: Any, ctx: Mapping[str, Any], suffix: str = "") -> Any:
    """A present, non-null leaf value checked against its row: converted (floats, tuples), or _BAD."""
    lo, hi, lo_open, hi_open, ref, what = _bounds(row, ctx)
    what += suffix
    kind = row.kind
    if kind == "float":
        if row.words and isinstance(v, str) and v in row.words:
            return v
        x = _as_float(v)
        ok = x is not None and _in_range(x, lo, hi, lo_open, hi_open)
    elif kind == "int":
        x = _as_int(v)
        ok = x is not None and not (lo is not None and x < lo) and not (row.choices and x not in row.choices)
    elif kind == "bool":
        x, ok = v, isinstance(v, bool)
    elif kind == "choice":
        if isinstance(v, str) and v in row.choices:
            return v
        hint = ""
        if isinstance(v, str):
            close = difflib.get_close_matches(v, row.choices, n=1, cutoff=0.6)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
        ck.err(p, what, v, hint)
        return _BAD
    elif kind == "name":
        x, ok = v, isinstance(v, str) and re.fullmatch(row.pattern, v) is not None
    elif kind == "floats":
        return _float_list(ck, row, p, v, what, lo, lo_open)
    elif kind == "ints":
        ok = (isinstance(v, (list, tuple)) and len(v) >= row.min_len
              and all(_as_int(c) is not None and c >= lo for c in v) and all(b == 2 * a for a, b in zip(v, v[1:])))
        x = tuple(int(c) for c in v) if ok else None
    elif kind == "names":
        return _name_list(ck, row, p, v, what)
    elif kind == "interval":
        x = None
        if isinstance(v, (list, tuple)) and len(v) == 2:
            a, b = _as_float(v[0]), _as_float(v[1])
            if (a is not None and b is not None and (lo is None or a > lo) and a < b and (hi is None or b < hi)
                    and (ref is None or a < ref < b)):
                x = (a, b)
        ok = x is not None
    else:  # pragma: no cover - every kind of the table is handled above
        raise ValueError(f"{row.path}: unknown kind {kind!r}")
    if not ok:
        ck.err(p, what, v)
        return _BAD
    if row.rule is not None and not row.rule[0](x):
        ck.err(p, row.rule[1], x)
        return _BAD
    return x


def _float_list(ck: _Checker, row: Key, p: str, v: Any, what: str, lo: float, lo_open: bool) -> Any:
    """A non-empty list of finite floats >= / > lo; with ``promote`` a scalar is a one-element tuple; with
    ``per_item`` one line per invalid element (at most _MAX_ITEM_ERRORS, then a summary)."""
    elem = _range_text("a float", lo, None, lo_open, True)
    if isinstance(v, (list, tuple)):
        items = list(v)
    elif row.promote and (_as_float(v) is not None or isinstance(v, numbers.Real) and not isinstance(v, bool)):
        items = [v]
    else:
        ck.err(p, what, v)
        return _BAD
    if not items:
        ck.err(p, what, v)
        return _BAD
    out: list[float] = []
    bad = 0
    for i, item in enumerate(items):
        x = _as_float(item)
        if x is None or not _in_range(x, lo, None, lo_open, True):
            bad += 1
            if row.per_item and bad <= _MAX_ITEM_ERRORS:
                ck.err(f"{p}[{i}]", elem, item)
        else:
            out.append(x)
    if bad:
        if not row.per_item:
            ck.err(p, what, v)
        elif bad > _MAX_ITEM_ERRORS:
            ck.err(p, what, v, f" ({bad} invalid elements in all)")
        return _BAD
    if row.increasing and any(b <= a for a, b in zip(out, out[1:])):
        ck.err(p, what, v)
        return _BAD
    return tuple(out)


def _name_list(ck: _Checker, row: Key, p: str, v: Any, what: str) -> Any:
    """A non-empty list of distinct names from ``row.choices``; with ``per_item`` one line per invalid name
    (with a suggestion), else one line for the list."""
    if not (isinstance(v, (list, tuple)) and v):
        ck.err(p, what, v)
        return _BAD
    if not row.per_item:
        if all(isinstance(x, str) and x in row.choices for x in v) and len(set(v)) == len(v):
            return tuple(v)
        ck.err(p, what, v)
        return _BAD
    bad = 0
    for i, name in enumerate(v):
        if not (isinstance(name, str) and name in row.choices):
            bad += 1
            if bad > _MAX_ITEM_ERRORS:
                continue
            hint = ""
            if isinstance(name, str):
                close = difflib.get_close_matches(name, row.choices, n=1, cutoff=0.6)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
            ck.err(f"{p}[{i}]", "one of " + ", ".join(row.choices), name, hint)
    if bad > _MAX_ITEM_ERRORS:
        ck.err(p, what, v, f" ({bad} invalid elements in all)")
    if bad:
        return _BAD
    if len(set(v)) != len(v):
        ck.err(p, what, v, " (duplicates)")
        return _BAD
    return tuple(v)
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
    rest_tolerance: float = 1.0e-10  # |u|/|piston velocity| below which the bed ahead of the wave is at rest

    def to_dict(self) -> dict[str, Any]:
        return {"flow": self.flow, "order": self.order, "limiter": self.limiter, "cfl": self.cfl,
                "star_state": self.star_state, "rest_tolerance": self.rest_tolerance,
                "compaction": {"mu_acc": self.mu_acc, "tau": self.tau}}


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
class Shell(_Block):
    """The radial grid of the pore shell's heat equation (docs/hotspot_shell.md 3.1): ``nodes`` (>= 3) nodes in
    the mass coordinate, clustered at the pore surface with the exponential ``stretch`` b (> 0)."""

    nodes: int = 16
    stretch: float = 6.0


@dataclass(frozen=True)
class Hotspot(_Block):
    """Pore-surface temperature model (physics.md section 5).

    conductivity lambda_s (W/m/K, > 0), profile_exponent n (>= 1), pore_radius R_g0 (m, > 0, or ``"grain"``:
    one pore per grain of porosity.field.grain_size, see :attr:`Config.resolved_pore_radius`) and
    energy_budget: ``"auto"`` (u_p^2/2 of the left piston, see :attr:`Config.resolved_energy_budget`) or a
    float in J/kg (> 0) against which the deposited heat E_hs is compared.  source: ``configuration`` (the
    paper's beta_s Rdot, physics.md 5.5: not paid for by the flow) | ``dissipation`` (F2 only: the fraction
    dissipation_fraction in [0, 1] of the solid's dissipation in the finite-rate relaxation, taken out of the
    flow's energy; docs/energy.md).  model: ``closure`` (the algebraic closure of physics.md 5.6) | ``shell``
    (the heat equation in the pore's solid shell on the radial grid ``shell``, with the thermal-runaway
    criterion; docs/hotspot_shell.md).
    """

    conductivity: float
    profile_exponent: float
    pore_radius: str | float
    energy_budget: str | float = "auto"
    source: str = "configuration"
    dissipation_fraction: float = 1.0
    model: str = "closure"
    shell: Shell = Shell()


@dataclass(frozen=True)
class Reaction(_Block):
    """Arrhenius rate (physics.md 6.1): Z (1/s, >= 0), T_activation (K, > 0), prefactor
    ``gas_mass_fraction`` | ``solid_mass_fraction``; heat (J/kg, >= 0): the heat of reaction released in the
    pore shell (hotspot.model shell only; docs/hotspot_shell.md 2.3)."""

    Z: float
    T_activation: float
    prefactor: str
    heat: float = 5.68e6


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
    """Ignition thresholds ``T_ig`` (K; positive, strictly increasing), the probe, and ``material_frame``: also
    accumulate the residence statistics along the solid's path (carried with the solid mass; physics.md 6.8)."""

    T_ig: tuple[float, ...]
    probe: Probe
    material_frame: bool = False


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
# Validation: the table pass (every key by its row), then the rules between keys
# ----------------------------------------------------------------------------------------------------


def _build_model(v: Mapping[str, Any]) -> Model:
    return Model(v["flow"], v["order"], v["limiter"], v["cfl"], v["star_state"], mu_acc=v["compaction"]["mu_acc"],
                 tau=v["compaction"]["tau"], rest_tolerance=v["rest_tolerance"])


def _build_rare_event(v: Mapping[str, Any]) -> RareEvent:
    return RareEvent(v["method"], v["performance"], v["p0"], v["n_per_level"], v["max_levels"], v["seed"],
                     v["targets"]["T_ig"], v["targets"]["p_min"])


def _targets(v: Mapping[str, Any] | None) -> tuple[tuple[str, float], ...]:
    return tuple((name, x) for name, x in (v or {}).items() if x is not None)


def _build_mlmc(v: Mapping[str, Any]) -> Mlmc:
    return Mlmc(v["cells"], v["start_levels"], v["initial_samples"], _targets(v["quantities"]),
                _targets(v["exceedance"]), v["thresholds"], v["smoothing"]["width"], v["smoothing"]["rate"],
                v["chunk_size"], v["max_rounds"], v["seed"])


def _build(cls):
    return lambda v: cls(**v)


#: The dataclass each block is built into (blocks not listed stay mappings of their values).
_BUILD = {
    "model": _build_model,
    "materials.solid": _build(Phase),
    "materials.gas": _build(Phase),
    "materials": _build(Materials),
    "configuration_energy": _build(ConfigurationEnergy),
    "grid": _build(Grid),
    "time": _build(Time),
    "initial.left": _build(State),
    "initial.right": _build(State),
    "initial": _build(Initial),
    "boundary.left": _build(Side),
    "boundary.right": _build(Side),
    "boundary": _build(Boundary),
    "hotspot.shell": _build(Shell),
    "hotspot": _build(Hotspot),
    "reaction": _build(Reaction),
    "porosity.field": _build(Field),
    "porosity": _build(Porosity),
    "monte_carlo": _build(MonteCarlo),
    "analysis.probe": _build(Probe),
    "analysis": _build(Analysis),
    "output": _build(Output),
    "rare_event": _build_rare_event,
    "mlmc": _build_mlmc,
}


def _field_rule(ck: _Checker, v: Mapping[str, Any], raw: Mapping, p: str) -> bool:
    """A Gaussian field's grain resolves its covariance: grain_size >= correlation_length / ratio."""
    corr, grain = v["correlation_length"], v["grain_size"]
    if (v["type"] == "gaussian" and _valid(corr) and _valid(grain)
            and corr > GAUSSIAN_MAX_LENGTH_RATIO * grain):
        ck.err(f"{p}.grain_size", f"a float >= correlation_length/{_num(GAUSSIAN_MAX_LENGTH_RATIO)} = "
               f"{_num(corr / GAUSSIAN_MAX_LENGTH_RATIO)} (m) for type 'gaussian'", raw.get("grain_size"))
        return False
    return True


def _rare_event_rule(ck: _Checker, v: Mapping[str, Any], raw: Mapping, p: str) -> bool:
    """p0 n_per_level chains of 1/p0 states: p0 n must be a positive integer dividing n (physics.md 6.5)."""
    p0, n = v["p0"], v["n_per_level"]
    if not (_valid(p0) and _valid(n)) or v["seed"] is _BAD:
        return True
    n_c = p0 * n
    if abs(n_c - round(n_c)) > 1e-9 or round(n_c) < 1 or n % round(n_c):
        ck.err(f"{p}.n_per_level", f"an integer n with p0 n a positive integer dividing n (rare_event.p0 = {_num(p0)})",
               raw.get("n_per_level"))
        return False
    return True


def _start_levels_rule(ck: _Checker, v: Mapping[str, Any], raw: Mapping, p: str) -> bool:
    """start_levels within the levels of cells."""
    cells, start = v["cells"], v["start_levels"]
    if _valid(cells) and _valid(start) and start > len(cells):
        ck.err(f"{p}.start_levels", f"an integer in 3..{len(cells)} (the levels of mlmc.cells)", start)
        return False
    return True


def _targets_rule(ck: _Checker, v: Mapping[str, Any], raw: Mapping, p: str) -> bool:
    """At least one target RMSE (once both maps are valid)."""
    ok = True
    maps_ok = v["quantities"] is not _BAD and v["exceedance"] is not _BAD and not any(
        e.startswith((f"{p}.quantities", f"{p}.exceedance")) for e in ck.errors)
    if maps_ok and not _targets(v["quantities"]) and not _targets(v["exceedance"]):
        ck.err(f"{p}.quantities", "at least one target RMSE in mlmc.quantities or mlmc.exceedance",
               raw.get("quantities", _MISSING))
        ok = False
    return ok


#: Rules between the keys of one block, on the values that are valid so far; True if they hold.  Each runs
#: right after the key it names (its anchor).
_RULES = {"porosity.field": (("grain_size", _field_rule),), "rare_event": (("seed", _rare_event_rule),),
          "mlmc": (("start_levels", _start_levels_rule), ("exceedance", _targets_rule))}


def _valid(x: Any) -> bool:
    return x is not None and x is not _BAD


def _validate(ck: _Checker, d: Mapping) -> Config | None:
    for key in d:
        if not (isinstance(key, str) and key in _SCHEMA):
            ck.unknown("", key, _SCHEMA)
    ctx: dict[str, Any] = {}
    parts: dict[str, Any] = {}
    for row in _CHILDREN[""]:
        if row.name in _OTHER_FILES or row.kind == "sweep" or row.name == "sensitivity":
            continue  # the sweep and the sensitivity block are checked on the valid config below
        parts[row.name] = _check_key(ck, row, d, row.name, ctx)
    model, hotspot, output, porosity = parts["model"], parts["hotspot"], parts["output"], parts["porosity"]
    if _valid(hotspot) and _valid(model) and hotspot.source == "dissipation" and model.flow != "finite_rate":
        ck.err("hotspot.source", "'configuration' unless model.flow is 'finite_rate' (the dissipation route takes "
               "the heat from the finite-rate relaxation, docs/energy.md)", hotspot.source)
    if _valid(hotspot) and _valid(output) and hotspot.source == "dissipation" and not output.energy_audit:
        ck.err("output.energy_audit", "true when hotspot.source is 'dissipation' (its energy budget is the audit, "
               "docs/energy.md)", output.energy_audit)
    per_cell = porosity is not _BAD and (porosity is None or porosity.field.grain_size is None)
    if _valid(hotspot) and hotspot.pore_radius == "grain" and per_cell:
        ck.err("hotspot.pore_radius", "a float > 0 (m), or 'grain' with a physical bed (porosity.field.grain_size "
               "set)", "grain")
    if _valid(parts["mlmc"]) and per_cell:
        ck.err("mlmc", "a study with a physical bed (porosity.field.grain_size set): the levels need the same bed "
               "on every grid, and a per-cell field changes with the grid", "a per-cell field" if porosity is not None
               else "porosity: null")
    if ck.errors:
        return None
    sweep = None
    if d.get("sweep") is not None:
        sweep = _check_sweep(ck, d)
        if sweep is None:
            return None
    if any(part is _BAD for part in parts.values()):  # pragma: no cover - every invalid key records an error
        ck.errors.append("<config>: expected a valid configuration, got an invalid block")
        return None
    cfg = Config(**parts, sweep=sweep)
    if d.get("sensitivity") is not None:
        sensitivity = _check_sensitivity(ck, d, cfg)
        if sensitivity is None:
            return None
        cfg = dataclasses.replace(cfg, sensitivity=sensitivity)
    return cfg


def convergence_block(block: Any, study: Mapping) -> dict[str, Any]:
    """The ``convergence:`` block of a convergence study file (pipeline/convergence.py, docs/finite_rate.md)
    checked against the table's ``convergence`` rows, with the defaults of the keys it leaves out (the values
    as given); ``study`` is the rest of the file.  Raises :class:`ConfigError` listing every problem."""
    ck = _Checker()
    row = KEY_ROWS["convergence"]
    values = _check_key(ck, row, {"convergence": block}, "convergence", {})
    grid = study.get("grid", {}).get("cells") if isinstance(study.get("grid"), dict) else None
    por = study.get("porosity")
    field = por.get("field") if isinstance(por, dict) else None
    per_cell = not (isinstance(field, dict) and field.get("grain_size") is not None)
    mc_cells = values["mc_cells"] if isinstance(values, dict) else None
    if per_cell and isinstance(grid, int) and mc_cells is not None:
        bad = [n for n in mc_cells if n % grid]
        if bad:
            ck.err("convergence.mc_cells", f"multiples of grid.cells = {grid} (the beds are sampled on that grid and "
                   "injected piecewise-constant)", bad)
    if ck.errors:
        raise ConfigError(ck.errors)
    return {**copy.deepcopy(CONVERGENCE_DEFAULTS), **block}
_NAME_RE = re.compile(_NAME_PATTERN)
#: how far into the tails of a normal input its values are checked against the key's range (standard deviations)
NORMAL_CHECK_SDS = 6.0


def _input_key(ck: _Checker, key: str, d: Mapping, path: str, row: Key | None = None) -> Any:
    """One key of a sensitivity input (rows ``sensitivity.inputs.*.<key>``): its value, None or _BAD."""
    return _check_key(ck, row or KEY_ROWS[f"sensitivity.inputs.*.{key}"], d, f"{path}.{key}", {})


def _check_distribution(ck: _Checker, v: Any, path: str) -> SensitivityInput | None:
    """One input's distribution: the keys its kind needs (bounds; mean and sd), no others."""
    d = _check_block(ck, KEY_ROWS["sensitivity.inputs.*"], v, path, {}, walk=False)
    if d is _BAD:
        return None
    kind = _input_key(ck, "distribution", d, path)
    if kind is _BAD:
        return None
    bounds = mean = sd = None
    ok = True
    if kind in ("uniform", "log_uniform", "truncated_normal"):
        row = KEY_ROWS["sensitivity.inputs.*.bounds"]
        if kind == "log_uniform":
            row = dataclasses.replace(row, lo=0.0, expected="two floats [lo, hi] with 0 < lo < hi (SI)")
        bounds = _input_key(ck, "bounds", d, path, row)
        ok = bounds is not _BAD
    elif d.get("bounds") is not None:
        ck.err(f"{path}.bounds", f"no bounds for distribution {kind!r} (use truncated_normal)", d["bounds"])
        ok = False
    if kind in ("normal", "truncated_normal"):
        mean = _input_key(ck, "mean", d, path)
        sd = _input_key(ck, "sd", d, path)
        ok = ok and mean is not _BAD and sd is not _BAD
    else:
        for key in ("mean", "sd"):
            if d.get(key) is not None:
                ck.err(f"{path}.{key}", f"no {key} for distribution {kind!r}", d[key])
                ok = False
    group = _input_key(ck, "group", d, path)
    return SensitivityInput(kind, bounds, mean, sd, group) if ok and group is not _BAD else None


def _support_ends(spec: SensitivityInput) -> tuple[float, float]:
    if spec.bounds is not None:
        return spec.bounds
    return spec.mean - NORMAL_CHECK_SDS * spec.sd, spec.mean + NORMAL_CHECK_SDS * spec.sd


def _check_sensitivity(ck: _Checker, d: Mapping, cfg: Config) -> Sensitivity | None:
    """The ``sensitivity`` block: defaults for the optional keys, the inputs and their distributions (each end
    of an input's range must be a valid value of its config key), the quantities and the microstructure."""
    path = "sensitivity"
    raw = d["sensitivity"]
    block = KEY_ROWS[path]
    if _check_block(ck, block, raw, path, {}, walk=False) is _BAD:
        return None
    if ck.errors:
        return None
    if d.get("sweep") is not None:
        ck.errors.append("sensitivity: expected a study without a sweep block (a sensitivity study runs one point)")
        return None
    ctx: dict[str, Any] = {}

    def key(name: str) -> Any:
        value = _check_key(ck, KEY_ROWS[f"{path}.{name}"], raw, f"{path}.{name}", ctx, block.fill)
        return None if value is _BAD else value

    method = key("method")
    model = key("model")
    n = key("N")
    if n is not None and method == "sobol" and (n < 4 or n & (n - 1)):
        ck.err("sensitivity.N", "a power of 2 >= 4 for method 'sobol' (base samples of the Sobol' sequence)", n)
        n = None
    seed = key("seed")
    sigma_index = key("sigma_index")
    micro = key("microstructure")
    chunk = key("chunk_size")
    conf = key("confidence")
    resamples = key("resamples")
    tol = key("tolerance")
    levels = key("levels")
    if ck.errors:
        return None
    solver = model == "solver"
    names = SOLVER_QUANTITIES if solver else ANALYTIC_QUANTITIES
    row = dataclasses.replace(KEY_ROWS["sensitivity.quantities"], choices=names, per_item=False,
                              expected=f"a non-empty list of unique names from {', '.join(names)} (model {model!r}), "
                                       "or null for all")
    quantities = _check_key(ck, row, raw, "sensitivity.quantities", ctx, block.fill)
    if quantities is _BAD:
        return None
    t_ig = key("T_ig")
    if t_ig is not None and t_ig not in cfg.analysis.T_ig:
        ck.err("sensitivity.T_ig", f"one of analysis.T_ig = {list(cfg.analysis.T_ig)} (K), or null for the first",
               raw["T_ig"])
        return None
    if solver and cfg.porosity is None:
        ck.errors.append("sensitivity: expected a porosity block with model 'solver' (the microstructure input and "
                         "the front level need it), got porosity: null")
        return None
    if cfg.porosity is not None and sigma_index is not None and sigma_index >= len(cfg.porosity.sigma):
        ck.err("sensitivity.sigma_index", f"an index into porosity.sigma (0..{len(cfg.porosity.sigma) - 1})",
               sigma_index)
        return None
    raw_inputs = raw.get("inputs")
    if not isinstance(raw_inputs, Mapping):
        raw_inputs = _MISSING if raw_inputs is None else raw_inputs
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

