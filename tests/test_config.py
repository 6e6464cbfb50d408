"""Tests of the config contract (design.md section 3): defaults, validation, overrides, round trip, and
the promise that loading never raises anything but ConfigError."""
from __future__ import annotations

import copy
import dataclasses
import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.config import (
    _SCHEMA,
    CONVERGENCE_DEFAULTS,
    DEFAULTS,
    KEY_ROWS,
    KEYS,
    MLMC_DEFAULTS,
    NO_DEFAULT,
    SENSITIVITY_DEFAULTS,
    Config,
    ConfigError,
    Initial,
    State,
    config_from_dict,
    key_table_markdown,
    key_unit,
    default_config,
    load_config,
    parse_override,
    yaml_load,
)

# design.md section 3, verbatim (comments included).
DESIGN_YAML = """\
study: paper                 # outputs go under results/<study>/
preset: paper                # recorded in every output
model:
  flow: kapila               # kapila (F0) | kapila_configuration (F1) | finite_rate (F2)
  order: 2                   # 1 | 2 (MUSCL + SSP-RK2)
  limiter: minmod            # minmod | vanleer
  cfl: 0.5
materials:
  solid: {gamma: 5.5, p_inf: 3.1139e9, cv: 1212.1, rho: 1903.0}
  gas:   {gamma: 1.4, p_inf: 0.0,      cv: 718.0,  rho: 1.1606}
configuration_energy: {A: 3.0e4, m: 1.01, n: 1.4, alpha_s0: 0.5}
grid: {length: 0.016, cells: 200}
time: {t_end: 34.0e-6, output_interval: 0.1e-6}
initial:                     # either a uniform bed ...
  type: uniform
  alpha_s: 0.8
  p: 1.0e5
  u: 0.0
# initial:                   # ... or a two-state Riemann problem (phase densities per side)
#   type: riemann
#   x0: 0.7
#   left:  {alpha_s: 0.99999999, rho_s: 1000.0, rho_g: 50.0, u: 0.0, p: 1.0e9}
#   right: {alpha_s: 1.0e-8,     rho_s: 1000.0, rho_g: 50.0, u: 0.0, p: 1.0e5}
boundary:
  left:  {type: piston, velocity: 60.0}     # piston | wall | transmissive
  right: {type: wall}
hotspot: {conductivity: 0.4538, profile_exponent: 5, pore_radius: 7.0e-6}
reaction: {Z: 5.0e19, T_activation: 2.65e4, prefactor: gas_mass_fraction}   # | solid_mass_fraction
porosity:                    # random initial alpha_s(x); absent = deterministic run
  mean: 0.8
  sigma: [0.01, 0.02, 0.03, 0.04, 0.05]
  field: {type: white_noise}                # | exponential {correlation_length} | gaussian {correlation_length}
  bounds: [0.55, 0.99]                      # truncation by resampling; rejection counts are recorded
monte_carlo: {realizations: 600, chunk_size: 50, seed: 20190624}
analysis:
  T_ig: [600.0, 650.0, 700.0, 750.0]
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.6e-4}   # x: auto = on the ensemble-mean front at t;
                                            # follow_front: also each realization's own front
output: {fields: [alpha_s, p, u, T_ps, rate], dtype: float32}
"""

EXTENSIONS = {
    ("model", "star_state"): "isentrope",
    ("model", "rest_tolerance"): 1.0e-10,
    ("monte_carlo", "max_failed_fraction"): 0.05,
    ("initial", "rho_s"): None,
    ("initial", "rho_g"): None,
    ("hotspot", "energy_budget"): "auto",
    ("model", "compaction"): {"mu_acc": 0.3, "tau": None},
    ("hotspot", "source"): "configuration",
    ("hotspot", "dissipation_fraction"): 1.0,
    ("output", "energy_audit"): False,
    ("hotspot", "model"): "closure",
    ("hotspot", "shell"): {"nodes": 16, "stretch": 6.0},
    ("reaction", "heat"): 5.68e6,
    ("analysis", "material_frame"): False,
}
PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper.yaml"

RIEMANN = {
    "type": "riemann",
    "x0": 0.7,
    "left": {"alpha_s": 0.99999999, "rho_s": 1000.0, "rho_g": 50.0, "u": 0.0, "p": 1.0e9},
    "right": {"alpha_s": 1.0e-8, "rho_s": 1000.0, "rho_g": 50.0, "u": 0.0, "p": 1.0e5},
}
WATER_AIR = {
    "grid": {"length": 1.0, "cells": 1000},
    "time": {"t_end": 240e-6, "output_interval": 10e-6},
    "materials": {"solid": {"gamma": 4.4, "p_inf": 6e8}, "gas": {"gamma": 1.4, "p_inf": 0.0}},
    "initial": RIEMANN,
    "boundary": {"left": {"type": "transmissive"}, "right": {"type": "transmissive"}},
    "porosity": None,
    "analysis": {"probe": {"t": 100e-6}},
}


def errors_of(d=None, overrides=()):
    """The error lines of an invalid config (fails the test if the config is valid)."""
    with pytest.raises(ConfigError) as info:
        config_from_dict({} if d is None else d, overrides)
    return info.value.errors


def assert_error(errors, key_path, *fragments):
    """Some line starts with '<key_path>: ' (or '<key_path>[i]: ') and contains every fragment."""
    hits = [e for e in errors
            if (e.startswith(key_path + ": ") or e.startswith(key_path + "["))
            and all(f in e for f in fragments)]
    assert hits, f"no error for {key_path!r} with {fragments} in:\n" + "\n".join(errors)


# --------------------------------------------------------------------------------------------------
# Defaults
# --------------------------------------------------------------------------------------------------


#: Where configs/paper.yaml (the built-in defaults) differs from design.md's example: fewer, larger chunk
#: jobs, half the saved frames, no saved velocity field.
PAPER_VS_DESIGN = {
    ("monte_carlo", "chunk_size"): 150,
    ("time", "output_interval"): 0.2e-6,
    ("output", "fields"): ["alpha_s", "p", "T_ps", "rate"],
}


def test_defaults_are_configs_paper_yaml():
    """One 'paper': the built-in defaults are read from configs/paper.yaml, and that file is complete."""
    paper = yaml_load(PAPER.read_text())
    assert DEFAULTS == paper
    assert load_config(PAPER).to_dict() == paper == default_config().to_dict()


def test_defaults_equal_design_yaml_plus_extensions():
    expected = yaml_load(DESIGN_YAML)
    for (block, key), value in EXTENSIONS.items():
        assert key not in expected[block]
        expected[block][key] = value
    for (block, key), value in PAPER_VS_DESIGN.items():
        assert expected[block][key] != value
        expected[block][key] = value
    # the extension block outside design.md section 3: rare_event (subset simulation, physics.md 6.5)
    assert {k: v for k, v in DEFAULTS.items() if k != "rare_event"} == expected
    assert DEFAULTS["rare_event"]["method"] == "subset" and DEFAULTS["rare_event"]["p0"] == 0.1
    # same types too (floats stay floats, ints stay ints), so the YAML reads like the design text
    assert isinstance(DEFAULTS["materials"]["solid"]["p_inf"], float)
    assert isinstance(DEFAULTS["grid"]["cells"], int)


def test_loader_reads_exponent_floats_without_dot_or_sign():
    assert yaml_load("a: 3.1139e9\nb: 1e5\nc: 1.0e5\nd: 34.0e-6\ne: -.5e3\nf: 200") == {
        "a": 3.1139e9, "b": 1e5, "c": 1e5, "d": 34e-6, "e": -500.0, "f": 200}
    assert isinstance(yaml_load("200"), int)


def test_design_yaml_file_gives_default_config(tmp_path):
    path = tmp_path / "paper.yaml"
    path.write_text(DESIGN_YAML)
    cfg = load_config(path, [f"{'.'.join(k)}={v}" for k, v in PAPER_VS_DESIGN.items()])
    assert cfg == default_config() == config_from_dict({})
    assert load_config(str(path), [f"{'.'.join(k)}={v}" for k, v in PAPER_VS_DESIGN.items()]) == cfg


def test_default_config_values():
    cfg = default_config()
    assert isinstance(cfg, Config)
    assert cfg.study == "paper" and cfg.preset == "paper"
    assert cfg.model.flow == "kapila" and cfg.model.order == 2 and cfg.model.star_state == "isentrope"
    assert cfg.materials.solid.p_inf == 3.1139e9 and cfg.materials.gas.rho == 1.1606
    assert cfg.configuration_energy.A == 3.0e4 and cfg.configuration_energy.alpha_s0 == 0.5
    assert cfg.grid.cells == 200 and math.isclose(cfg.dx, 8e-5)
    assert cfg.time.t_end == 34e-6
    assert cfg.initial == Initial("uniform", 0.8, 1e5, 0.0)
    assert cfg.initial.rho_s is None and cfg.initial.left is None
    assert cfg.boundary.left.type == "piston" and cfg.boundary.left.velocity == 60.0
    assert cfg.boundary.right.type == "wall" and cfg.boundary.right.velocity is None
    assert cfg.hotspot.profile_exponent == 5.0 and cfg.hotspot.energy_budget == "auto"
    assert cfg.resolved_energy_budget == pytest.approx(1800.0)
    assert cfg.reaction.T_activation == 2.65e4
    assert cfg.porosity.sigma == (0.01, 0.02, 0.03, 0.04, 0.05)
    assert cfg.porosity.bounds == (0.55, 0.99)
    assert cfg.porosity.field.type == "white_noise" and cfg.porosity.field.correlation_length is None
    assert cfg.monte_carlo.seed == 20190624 and cfg.monte_carlo.max_failed_fraction == 0.05
    assert cfg.n_chunks() == 4
    assert cfg.chunk_realizations(3) == range(450, 600)
    assert cfg.analysis.T_ig == (600.0, 650.0, 700.0, 750.0)
    assert cfg.analysis.probe.x == "auto" and cfg.analysis.probe.follow_front is True
    assert cfg.output.fields == ("alpha_s", "p", "T_ps", "rate")
    assert cfg.output.dtype == "float32"
    assert cfg.to_dict() == DEFAULTS


def test_config_is_frozen_and_hashable():
    cfg = default_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.grid.cells = 3  # type: ignore[misc]
    assert hash(cfg) == hash(default_config())


def test_n_chunks_rounds_up():
    cfg = config_from_dict({"monte_carlo": {"realizations": 101, "chunk_size": 50}})
    assert cfg.n_chunks() == 3
    assert list(cfg.chunk_realizations(2)) == [100]
    with pytest.raises(IndexError):
        cfg.chunk_realizations(3)


def test_defaults_are_not_mutated():
    before = copy.deepcopy(DEFAULTS)
    d = {"porosity": {"sigma": [0.5]}, "initial": RIEMANN, "grid": {"length": 1.0}}
    d_before = copy.deepcopy(d)
    config_from_dict(d, ["porosity.field.type=gaussian", "porosity.field.correlation_length=1e-3",
                         "initial.left.p=2e9"])
    assert DEFAULTS == before and d == d_before


# --------------------------------------------------------------------------------------------------
# Range rules: every rule has a failing case naming its key path
# --------------------------------------------------------------------------------------------------

RANGE_CASES = [
    # (override, key path in the error line)
    ("grid.cells=2", "grid.cells"),
    ("grid.cells=200.0", "grid.cells"),
    ("grid.cells=true", "grid.cells"),
    ("grid.length=0", "grid.length"),
    ("grid.length=-1.0", "grid.length"),
    ("time.t_end=0", "time.t_end"),
    ("time.output_interval=0", "time.output_interval"),
    ("time.output_interval=1e-3", "time.output_interval"),
    ("materials.solid.gamma=1.0", "materials.solid.gamma"),
    ("materials.gas.gamma=0.5", "materials.gas.gamma"),
    ("materials.solid.p_inf=-1", "materials.solid.p_inf"),
    ("materials.gas.cv=0", "materials.gas.cv"),
    ("materials.solid.rho=0", "materials.solid.rho"),
    ("materials.solid.rho=.nan", "materials.solid.rho"),
    ("model.cfl=0", "model.cfl"),
    ("model.cfl=1.5", "model.cfl"),
    ("model.order=3", "model.order"),
    ("model.order=2.0", "model.order"),
    ("model.limiter=superbee", "model.limiter"),
    ("model.flow=euler", "model.flow"),
    ("model.star_state=shock", "model.star_state"),
    ("boundary.left.type=inflow", "boundary.left.type"),
    ("boundary.right.type=3", "boundary.right.type"),
    ("boundary.left.velocity=.inf", "boundary.left.velocity"),
    ("boundary.right.type=piston", "boundary.right.velocity"),
    ("initial.alpha_s=0", "initial.alpha_s"),
    ("initial.alpha_s=1", "initial.alpha_s"),
    ("initial.p=0", "initial.p"),
    ("initial.u=.nan", "initial.u"),
    ("initial.rho_s=0", "initial.rho_s"),
    ("initial.rho_g=-1.0", "initial.rho_g"),
    ("initial.type=shock", "initial.type"),
    ("initial.type=riemann", "initial.x0"),
    ("initial.type=riemann", "initial.left"),
    ("configuration_energy.A=-1", "configuration_energy.A"),
    ("configuration_energy.m=0", "configuration_energy.m"),
    ("configuration_energy.n=0.5", "configuration_energy.n"),
    ("configuration_energy.alpha_s0=1", "configuration_energy.alpha_s0"),
    ("configuration_energy.alpha_s0=-0.1", "configuration_energy.alpha_s0"),
    ("hotspot.conductivity=0", "hotspot.conductivity"),
    ("hotspot.pore_radius=-7e-6", "hotspot.pore_radius"),
    ("hotspot.profile_exponent=0.5", "hotspot.profile_exponent"),
    ("hotspot.energy_budget=0", "hotspot.energy_budget"),
    ("hotspot.energy_budget=manual", "hotspot.energy_budget"),
    ("reaction.Z=-1", "reaction.Z"),
    ("reaction.T_activation=0", "reaction.T_activation"),
    ("reaction.prefactor=mass", "reaction.prefactor"),
    ("porosity.mean=0", "porosity.mean"),
    ("porosity.mean=1.0", "porosity.mean"),
    ("porosity.sigma=[0.01, -0.02]", "porosity.sigma"),
    ("porosity.sigma=[.inf]", "porosity.sigma"),
    ("porosity.sigma=[]", "porosity.sigma"),
    ("porosity.sigma=abc", "porosity.sigma"),
    ("porosity.field.type=pink", "porosity.field.type"),
    ("porosity.field.type=exponential", "porosity.field.correlation_length"),
    ("porosity.field={type: gaussian, correlation_length: 0}", "porosity.field.correlation_length"),
    ("porosity.field.grain_size=0", "porosity.field.grain_size"),
    ("porosity.field.grain_size=-1e-4", "porosity.field.grain_size"),
    ("porosity.field.grain_size=0.02", "porosity.field.grain_size"),  # longer than the bed
    ("porosity.field.grain_size=1e-9", "porosity.field.grain_size"),  # more than MAX_GRAINS grains
    ("porosity.field.grain_size=fine", "porosity.field.grain_size"),
    ("porosity.field={type: gaussian, correlation_length: 1.0, grain_size: 1.0e-4}", "porosity.field.grain_size"),
    ("porosity.bounds=[0.9, 0.99]", "porosity.bounds"),  # lo above the mean
    ("porosity.bounds=[0.5, 0.7]", "porosity.bounds"),  # hi below the mean
    ("porosity.bounds=[0.0, 0.99]", "porosity.bounds"),
    ("porosity.bounds=[0.55, 1.0]", "porosity.bounds"),
    ("porosity.bounds=[0.55]", "porosity.bounds"),
    ("porosity.bounds=0.5", "porosity.bounds"),
    ("monte_carlo.realizations=0", "monte_carlo.realizations"),
    ("monte_carlo.chunk_size=0", "monte_carlo.chunk_size"),
    ("monte_carlo.chunk_size=2.5", "monte_carlo.chunk_size"),
    ("monte_carlo.seed=-1", "monte_carlo.seed"),
    ("monte_carlo.max_failed_fraction=1.5", "monte_carlo.max_failed_fraction"),
    ("analysis.T_ig=[]", "analysis.T_ig"),
    ("analysis.T_ig=[600.0, -1.0]", "analysis.T_ig"),
    ("analysis.T_ig=[700.0, 600.0]", "analysis.T_ig"),
    ("analysis.T_ig=[600.0, 600.0]", "analysis.T_ig"),
    ("analysis.probe.t=0", "analysis.probe.t"),
    ("analysis.probe.t=1e-3", "analysis.probe.t"),
    ("analysis.probe.x=0.5", "analysis.probe.x"),
    ("analysis.probe.x=-0.001", "analysis.probe.x"),
    ("analysis.probe.x=left", "analysis.probe.x"),
    ("analysis.probe.follow_front=1", "analysis.probe.follow_front"),
    ("analysis.probe.front_window=-1e-4", "analysis.probe.front_window"),
    ("analysis.probe.front_window=wide", "analysis.probe.front_window"),
    ("output.fields=[]", "output.fields"),
    ("output.fields=[p, p]", "output.fields"),
    ("output.fields=[p, pressure]", "output.fields"),
    ("output.dtype=float16", "output.dtype"),
    ("study=''", "study"),
    ("study=a/b", "study"),
    ("study=..", "study"),
    ("study=3", "study"),
    ("preset=''", "preset"),
    ("preset=null", "preset"),
    ("model=3", "model"),
    ("porosity=0.5", "porosity"),
]


@pytest.mark.parametrize("override, key_path", RANGE_CASES)
def test_range_rules(override, key_path):
    errors = errors_of({}, [override])
    assert_error(errors, key_path, "expected", "got")


def test_error_line_format():
    assert errors_of({"grid": {"cells": 2}}) == ["grid.cells: expected an integer >= 4, got 2"]
    assert errors_of({"model": {"limitr": "minmod"}}) == [
        "model.limitr: unknown key (did you mean 'limiter'?)"]
    assert errors_of({"grid": {"length": float("nan")}}) == [
        "grid.length: expected a float > 0, got nan"]


def test_riemann_rules():
    base = {**WATER_AIR, "initial": {**RIEMANN, "x0": 1.0}}
    assert_error(errors_of(base), "initial.x0", "strictly inside")
    base = {**WATER_AIR, "initial": {**RIEMANN, "x0": 0.0}}
    assert_error(errors_of(base), "initial.x0")
    left = {**RIEMANN["left"], "alpha_s": 1.0, "p": 0.0}
    errs = errors_of({**WATER_AIR, "initial": {**RIEMANN, "left": left}})
    assert_error(errs, "initial.left.alpha_s")
    assert_error(errs, "initial.left.p")
    right = {k: v for k, v in RIEMANN["right"].items() if k != "rho_g"}
    assert_error(errors_of({**WATER_AIR, "initial": {**RIEMANN, "right": right}}),
                 "initial.right.rho_g", "missing")
    errs = errors_of({**WATER_AIR, "initial": {**RIEMANN, "left": {**RIEMANN["left"], "T": 3}}})
    assert_error(errs, "initial.left.T", "unknown key")


def test_unknown_keys_at_every_depth_with_suggestions():
    errs = errors_of({"modle": {}, "grid": {"cell": 200}, "materials": {"solid": {"gama": 5.5}},
                      "porosity": {"field": {"type": "gaussian", "corr_length": 1e-3}}})
    assert_error(errs, "modle", "unknown key", "'model'")
    assert_error(errs, "grid.cell", "unknown key", "'cells'")
    assert_error(errs, "materials.solid.gama", "unknown key", "'gamma'")
    assert_error(errs, "porosity.field.corr_length", "unknown key")
    assert_error(errs, "porosity.field.correlation_length", "required")
    errs = errors_of({"zzz": 1, 3: 4})
    assert_error(errs, "zzz", "unknown key", "valid keys")
    assert_error(errs, "3", "unknown key")


def test_type_rules():
    assert_error(errors_of({"model": {"cfl": True}}), "model.cfl")
    assert_error(errors_of({"model": {"cfl": "0.5"}}), "model.cfl")  # no string coercion
    assert_error(errors_of({"grid": {"cells": 200.0}}), "grid.cells")
    assert_error(errors_of({"materials": {"solid": {"rho": float("inf")}}}), "materials.solid.rho")
    assert_error(errors_of({"grid": {"length": 10 ** 400}}), "grid.length")
    cfg = config_from_dict({"grid": {"length": 1}, "model": {"cfl": 1}})
    assert cfg.grid.length == 1.0 and isinstance(cfg.grid.length, float)
    assert isinstance(cfg.model.cfl, float)


def test_multiple_errors_reported_together():
    errs = errors_of({"grid": {"cells": 1, "length": -1.0}, "model": {"cfl": 2.0, "limitr": "x"},
                      "monte_carlo": {"seed": -5}, "output": {"dtype": "int8"}})
    for key in ("grid.cells", "grid.length", "model.cfl", "model.limitr", "monte_carlo.seed",
                "output.dtype"):
        assert_error(errs, key)
    assert len(errs) == 6
    with pytest.raises(ConfigError) as info:
        config_from_dict({"grid": {"cells": 1, "length": -1.0}})
    assert str(info.value) == "\n".join(info.value.errors)
    assert len(str(info.value).splitlines()) == 2


# --------------------------------------------------------------------------------------------------
# Merge semantics, typed blocks, optional keys
# --------------------------------------------------------------------------------------------------


def test_riemann_block_replaces_uniform_default():
    cfg = config_from_dict(WATER_AIR)
    assert cfg.initial.type == "riemann"
    assert cfg.initial.alpha_s is None and cfg.initial.p is None
    assert cfg.initial.left == State(0.99999999, 1000.0, 50.0, 0.0, 1.0e9)
    assert cfg.initial.x0 == 0.7
    assert cfg.porosity is None
    assert cfg.materials.solid == dataclasses.replace(cfg.materials.solid, gamma=4.4, p_inf=6e8)
    assert cfg.materials.solid.cv == 1212.1  # merged from the defaults


def test_uniform_block_merges_with_default():
    cfg = config_from_dict({"initial": {"alpha_s": 0.7, "rho_s": 1800.0}})
    assert cfg.initial == Initial("uniform", 0.7, 1e5, 0.0, 1800.0, None)


def test_boundary_type_switch_drops_piston_velocity():
    cfg = config_from_dict({"boundary": {"left": {"type": "wall"}}})
    assert cfg.boundary.left.velocity is None
    assert cfg.resolved_energy_budget is None
    cfg = config_from_dict({"boundary": {"left": {"velocity": 100.0}}})
    assert cfg.boundary.left.type == "piston" and cfg.resolved_energy_budget == pytest.approx(5000.0)
    cfg = config_from_dict({"hotspot": {"energy_budget": 2500}})
    assert cfg.hotspot.energy_budget == 2500.0 and cfg.resolved_energy_budget == 2500.0


def test_porosity_null_absent_and_scalar_sigma():
    assert config_from_dict({"porosity": None}).porosity is None
    assert config_from_dict({}).porosity == default_config().porosity
    cfg = config_from_dict({"porosity": {"sigma": 0.03}})
    assert cfg.porosity.sigma == (0.03,)
    assert cfg.porosity.mean == 0.8
    cfg = config_from_dict({"porosity": {"field": {"type": "exponential", "correlation_length": 2e-4}}})
    assert cfg.porosity.field.type == "exponential" and cfg.porosity.field.correlation_length == 2e-4


def test_grain_size_is_a_length_in_metres_bounded_by_the_bed():
    assert default_config().porosity.field.grain_size is None  # paper: the per-cell field
    cfg = config_from_dict({"porosity": {"field": {"type": "gaussian", "correlation_length": 3e-4,
                                                   "grain_size": 1e-4}}})
    assert cfg.porosity.field.grain_size == 1e-4 and cfg.porosity.field.correlation_length == 3e-4
    assert config_from_dict({}, ["porosity.field.grain_size=1e-4", "porosity.field.grain_size=null"]) == default_config()
    assert config_from_dict({"grid": {"length": 0.016}}, ["porosity.field.grain_size=0.016"]).porosity.field.grain_size == 0.016
    assert errors_of({}, ["porosity.field.grain_size=0.02"]) == [
        "porosity.field.grain_size: expected a float in [grid.length/1048576 = 1.52588e-08, grid.length = 0.016] (m) "
        "or null (a per-cell field), got 0.02"]
    assert errors_of({}, ["porosity.field={type: gaussian, correlation_length: 1.0, grain_size: 1.0e-4}"]) == [
        "porosity.field.grain_size: expected a float >= correlation_length/1000 = 0.001 (m) for type 'gaussian', "
        "got 0.0001"]
    # the converged and convergence studies use the physical bed, paper keeps the paper's per-cell field
    for name in ("converged.yaml",):
        assert load_config(PAPER.parent / name).porosity.field.grain_size == 1e-4


def test_pore_radius_grain_puts_one_pore_in_every_grain():
    """hotspot.pore_radius: grain sets R_g0 from the grain size: the solid per pore, alpha_s / N_g, is one
    grain's volume pi d^3 / 6; it needs a physical bed."""
    from pipeline.run.parameters import pore_number_density

    d = 1.0e-4
    cfg = config_from_dict({"hotspot": {"pore_radius": "grain"},
                            "porosity": {"field": {"type": "white_noise", "grain_size": d}}})
    assert cfg.hotspot.pore_radius == "grain"
    assert cfg.porosity.mean / pore_number_density(cfg) == pytest.approx(math.pi * d**3 / 6, rel=1e-13)
    assert default_config().resolved_pore_radius == 7.0e-6
    line = ("hotspot.pore_radius: expected a float > 0 (m), or 'grain' with a physical bed "
            "(porosity.field.grain_size set), got 'grain'")
    assert errors_of({"hotspot": {"pore_radius": "grain"}}) == [line]
    assert errors_of({"hotspot": {"pore_radius": "grain"}, "porosity": None}) == [line]
    assert_error(errors_of({}, ["hotspot.pore_radius=grains"]), "hotspot.pore_radius", "'grain'")


def test_scalar_T_ig_is_promoted_and_long_lists_are_summarised():
    assert config_from_dict({"analysis": {"T_ig": 650}}).analysis.T_ig == (650.0,)
    errs = errors_of({"analysis": {"T_ig": [-1.0] * 100}})
    assert len(errs) == 6 and "100 invalid elements" in errs[-1]


def test_top_level_not_a_mapping():
    for bad in ([1, 2], "text", None, 3):
        with pytest.raises(ConfigError) as info:
            config_from_dict(bad)
        (line,) = info.value.errors
        assert line.startswith("<config>: expected a mapping")


# --------------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------------


def test_parse_override():
    assert parse_override("grid.cells=400") == (("grid", "cells"), 400)
    assert parse_override("porosity.sigma=[0.03]") == (("porosity", "sigma"), [0.03])
    assert parse_override("porosity=null") == (("porosity",), None)
    assert parse_override(" analysis.probe.x = 0.007") == (("analysis", "probe", "x"), 0.007)
    assert parse_override("study=a=b") == (("study",), "a=b")
    assert parse_override("initial.p=1e5") == (("initial", "p"), 1e5)
    for bad in ("foo", "=3", "a..b=1", "grid.cells=[1,"):
        with pytest.raises(ConfigError) as info:
            parse_override(bad)
        (line,) = info.value.errors
        assert ": expected" in line


def test_overrides_apply_after_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("grid: {cells: 100}\nporosity: {sigma: [0.01]}\n")
    cfg = load_config(path, ["grid.cells=400", "porosity.sigma=[0.03, 0.04]",
                             "analysis.probe.x=0.007", "model={order: 1, cfl: 0.8}"])
    assert cfg.grid.cells == 400
    assert cfg.porosity.sigma == (0.03, 0.04)
    assert cfg.analysis.probe.x == 0.007
    assert cfg.model.order == 1 and cfg.model.cfl == 0.8 and cfg.model.limiter == "minmod"
    assert load_config(path, ["porosity=null"]).porosity is None
    assert load_config(path, "grid.cells=50").grid.cells == 50  # a single string is one override


def test_override_restores_nulled_block():
    cfg = config_from_dict({"porosity": None}, ["porosity.sigma=[0.03]"])
    assert cfg.porosity == dataclasses.replace(default_config().porosity, sigma=(0.03,))


def test_override_riemann_switch():
    over = ["initial.type=riemann", "initial.x0=0.008",
            "initial.left={alpha_s: 0.8, rho_s: 1903.0, rho_g: 1.1606, u: 0.0, p: 2.0e5}",
            "initial.right={alpha_s: 0.8, rho_s: 1903.0, rho_g: 1.1606, u: 0.0, p: 1.0e5}"]
    cfg = config_from_dict({}, over)
    assert cfg.initial.type == "riemann" and cfg.initial.right.p == 1e5
    assert cfg.initial.alpha_s == 0.8  # kept (a point edit), ignored by riemann


def test_override_errors():
    errs = errors_of({}, ["model.limitr=vanleer"])
    assert_error(errs, "model.limitr", "unknown key", "'limiter'", "override")
    assert_error(errors_of({}, ["grid.cells.x=3"]), "grid.cells.x", "unknown key")
    assert_error(errors_of({}, ["foo"]), "foo", "key.path=value")
    assert_error(errors_of({}, ["nosuch.key=1"]), "nosuch", "unknown key")
    assert_error(errors_of({"model": 3}, ["model.cfl=0.5"]), "model", "mapping")
    errs = errors_of({}, ["grid.cells=2", "foo", "model.cfl=7"])  # all reported
    assert len(errs) == 3
    assert_error(errors_of({}, [3]), "(override)")


# --------------------------------------------------------------------------------------------------
# Round trip
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d, overrides", [
    ({}, []),
    (WATER_AIR, []),
    ({"porosity": None}, []),
    ({"porosity": {"sigma": 0.02, "field": {"type": "gaussian", "correlation_length": 1e-4}}}, []),
    ({"porosity": {"field": {"type": "white_noise", "grain_size": 1e-4}}, "hotspot": {"pore_radius": "grain"}}, []),
    ({"study": "1e5", "preset": "yes", "hotspot": {"energy_budget": 1234.5}}, []),
    ({}, ["initial.type=riemann", "initial.x0=0.008",
          "initial.left={alpha_s: 0.5, rho_s: 1.0, rho_g: 1.0, u: 1.0, p: 1.0}",
          "initial.right={alpha_s: 0.5, rho_s: 1.0, rho_g: 1.0, u: 1.0, p: 1.0}",
          "boundary.left.type=wall", "analysis.probe.x=0.0"]),
    ({"initial": {"rho_s": 1800.0, "rho_g": 2.0}, "boundary": {"right": {"type": "piston",
                                                                         "velocity": -5}}}, []),
])
def test_to_yaml_round_trip(tmp_path, d, overrides):
    cfg = config_from_dict(d, overrides)
    path = tmp_path / "resolved.yaml"
    path.write_text(cfg.to_yaml())
    assert load_config(path) == cfg
    assert config_from_dict(cfg.to_dict()) == cfg
    assert yaml.safe_load(cfg.to_yaml())["grid"] == cfg.to_dict()["grid"]


# --------------------------------------------------------------------------------------------------
# File errors
# --------------------------------------------------------------------------------------------------


def single_error(path, overrides=()):
    with pytest.raises(ConfigError) as info:
        load_config(path, overrides)
    (line,) = info.value.errors
    return line


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert single_error(path) == f"{path}: cannot read config file: No such file or directory"


def test_directory_instead_of_file(tmp_path):
    line = single_error(tmp_path)
    assert line.startswith(f"{tmp_path}: cannot read config file: ")


def test_bad_yaml(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("grid:\n  cells: 200\n length: [1, 2\n")
    line = single_error(path)
    assert line.startswith(f"{path}: invalid YAML at line ")
    assert " column " in line
    path.write_text("a: 1\n\tb: 2\n")
    assert single_error(path).startswith(f"{path}: invalid YAML at line 2 column")
    path.write_text("a: \x07\n")  # a control character (reader error)
    assert single_error(path).startswith(f"{path}: invalid YAML at line 1 column 4")
    path.write_text("a: !!python/object:os.system x\n")
    assert single_error(path).startswith(f"{path}: invalid YAML at line 1")
    path.write_text("[" * 5000)
    assert single_error(path).startswith(f"{path}: invalid YAML")


def test_non_mapping_and_empty(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    assert single_error(path).startswith(f"{path}: expected a mapping")
    path.write_text("")
    assert single_error(path).startswith(f"{path}: expected a mapping")


def test_undecodable_bytes(tmp_path):
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"grid: {cells: \xff\xfe}\n")
    assert single_error(path).startswith(f"{path}: cannot decode config file as UTF-8")


def test_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes("\ufeffgrid: {cells: 100}\n".encode())
    assert load_config(path).grid.cells == 100


def test_validation_errors_from_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("grid: {cells: 2}\nmodel: {limitr: minmod}\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.errors == ["model.limitr: unknown key (did you mean 'limiter'?)",
                                 "grid.cells: expected an integer >= 4, got 2"]


def test_bad_path_types():
    for bad in (None, 3, "bad\0name"):
        with pytest.raises(ConfigError):
            load_config(bad)


# --------------------------------------------------------------------------------------------------
# Property: any input gives a Config or a ConfigError with well-formed lines, never another exception
# --------------------------------------------------------------------------------------------------

_WORDS = ["auto", "riemann", "uniform", "piston", "wall", "transmissive", "gaussian", "exponential",
          "white_noise", "minmod", "vanleer", "kapila", "finite_rate", "float32", "p", "T_ps", "type",
          "velocity", "correlation_length", "x0", "left", "right", "sigma", "", "nan", "1e5"]
_KEYS = st.one_of(st.sampled_from(_WORDS), st.text(max_size=6), st.integers(-3, 3))
_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(0, 1), st.floats(0, 0.02),
    st.text(max_size=8), st.sampled_from(_WORDS),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(_KEYS, children, max_size=3)),
    max_leaves=8,
)


def _paths(node, prefix=()):
    """Every key path of a nested dict (inner nodes and leaves)."""
    out = []
    if isinstance(node, dict):
        for key, value in node.items():
            out.append(prefix + (key,))
            out.extend(_paths(value, prefix + (key,)))
    return out


def _contract_paths(schema, prefix=""):
    """(block paths, every key path) of the contract."""
    blocks, paths = set(), set()
    for key, sub in schema.items():
        path = prefix + key
        paths.add(path)
        if isinstance(sub, dict):
            blocks.add(path)
            b, p = _contract_paths(sub, path + ".")
            blocks |= b
            paths |= p
    return blocks, paths


_BLOCK_PATHS, _CONTRACT_PATHS = _contract_paths(_SCHEMA)


def _check_error(error: ConfigError, file_name=None):
    assert error.errors, "a ConfigError must carry at least one line"
    for line in error.errors:
        assert isinstance(line, str) and ": " in line, line
        assert "\n" not in line, line
        assert "internal error" not in line, line
        prefix = line.split(": ", 1)[0]
        assert prefix, line
        if file_name is not None and line.startswith(file_name + ": "):
            continue
        if prefix in ("<config>", "(override)") or "override" in line:
            continue
        key = re.sub(r"(\[\d+\])+$", "", prefix)
        if "unknown key" in line:  # the unknown key sits in a block of the contract (or at the top level)
            assert "." not in key or any(key.startswith(block + ".") for block in _BLOCK_PATHS), line
        else:  # a key of the contract, exactly (sweep and sensitivity lines name the keys they vary)
            assert key in _CONTRACT_PATHS or key.split(".")[0] in ("sweep", "sensitivity"), line


def _check_config(cfg: Config):
    assert isinstance(cfg, Config)
    assert config_from_dict(yaml_load(cfg.to_yaml())) == cfg


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_property_random_mutations(data):
    base = copy.deepcopy(data.draw(st.sampled_from([DEFAULTS, WATER_AIR])))
    for _ in range(data.draw(st.integers(1, 4))):
        paths = _paths(base)
        action = data.draw(st.sampled_from(["replace", "delete", "add", "replace"]))
        if action == "add" or not paths:
            parents = [p for p in [()] + paths if isinstance(_get(base, p), dict)]
            parent = _get(base, data.draw(st.sampled_from(parents)))
            parent[data.draw(_KEYS)] = data.draw(_VALUES)
            continue
        path = data.draw(st.sampled_from(paths))
        parent = _get(base, path[:-1])
        if action == "delete":
            del parent[path[-1]]
        else:
            parent[path[-1]] = data.draw(_VALUES)
    try:
        cfg = config_from_dict(base)
    except ConfigError as error:
        _check_error(error)
    else:
        _check_config(cfg)


def _get(node, path):
    for key in path:
        node = node[key]
    return node


_YAML_FRAGMENTS = st.sampled_from([
    "grid:", "  cells: 4", "  cells: 2", "  length: 1e-2", "porosity: null", "porosity:", "  sigma: 0.1",
    "- 1", "[", "]", "{", "}", ": ", "&a [*a]", "*a", "!!binary x", "? [1]\n: 2", "\t", "'", '"', "---",
    "initial: {type: riemann}", "model: {cfl: .nan}", "study: 1e5", "%YAML 1.1", "\x00", "\ufeff", "#",
])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=60),
                      st.lists(_YAML_FRAGMENTS, max_size=8).map("\n".join),
                      st.binary(max_size=40)),
       overrides=st.lists(st.one_of(st.text(max_size=20),
                                    st.sampled_from(["grid.cells=[", "porosity=", "x=1", "grid=3",
                                                     "initial.left.p=1", "porosity.sigma=.inf"])),
                          max_size=2))
def test_property_random_text(tmp_path, text, overrides):
    path = tmp_path / "random.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        cfg = load_config(path, overrides)
    except ConfigError as error:
        _check_error(error, file_name=str(path))
    else:
        _check_config(cfg)


# --------------------------------------------------------------------------------------------------
# The sensitivity block (docs/sensitivity.md)
# --------------------------------------------------------------------------------------------------

_SENS_INPUTS = {"model.compaction.mu_acc": {"distribution": "log_uniform", "bounds": [0.1, 0.9]},
                "boundary.left.velocity": {"distribution": "uniform", "bounds": [40.0, 80.0]}}


def _sens(**block):
    return {"sensitivity": {"inputs": _SENS_INPUTS, **block}}


def test_sensitivity_block_defaults_round_trip_and_the_paper_study_has_none():
    cfg = config_from_dict(_sens())
    s = cfg.sensitivity
    assert (s.method, s.model, s.N, s.microstructure, s.quantities, s.chunk_size) == ("sobol", "solver", 64, True,
                                                                                       None, 8)
    assert [k for k, _ in s.inputs] == list(_SENS_INPUTS) and s.inputs[0][1].bounds == (0.1, 0.9)
    assert config_from_dict(yaml_load(cfg.to_yaml())) == cfg
    # a study without the block resolves to the same YAML as before the block existed (paper bit-identical)
    assert default_config().sensitivity is None and "sensitivity" not in default_config().to_dict()


SENSITIVITY_CASES = [
    (_sens(method="sobl"), "sensitivity.method", "one of 'sobol', 'morris'"),
    (_sens(N=48), "sensitivity.N", "a power of 2 >= 4"),
    (_sens(N=2), "sensitivity.N", "a power of 2 >= 4"),
    (_sens(levels=3), "sensitivity.levels", "an even integer"),
    (_sens(confidence=1.0), "sensitivity.confidence", "in (0, 1)"),
    (_sens(quantities=["peak_T_ps", "peak"]), "sensitivity.quantities", "unique names from peak_T_ps"),
    (_sens(T_ig=610.0), "sensitivity.T_ig", "one of analysis.T_ig"),
    (_sens(sigma_index=5), "sensitivity.sigma_index", "an index into porosity.sigma"),
    (_sens(samples=3), "sensitivity.samples", "unknown key"),
    ({"sensitivity": {"N": 8}}, "sensitivity.inputs", "a mapping of config key paths"),
    ({"sensitivity": {"inputs": {"grid.cells": {"distribution": "uniform", "bounds": [100, 200]}}}},
     "sensitivity.inputs.grid.cells", "cannot be an input"),
    ({"sensitivity": {"inputs": {"monte_carlo.seed": {"distribution": "uniform", "bounds": [1, 2]}}}},
     "sensitivity.inputs.monte_carlo.seed", "cannot be an input"),
    ({"sensitivity": {"inputs": {"model.compaction.mu_ac": {"distribution": "uniform", "bounds": [0.1, 1]}}}},
     "sensitivity.inputs.model.compaction.mu_ac", "did you mean 'mu_acc'"),
    ({"sensitivity": {"inputs": {"model.compaction.mu_acc": {"distribution": "normal", "mean": 0.3, "sd": 0.1}}}},
     "sensitivity.inputs.model.compaction.mu_acc", "lower end of the distribution"),
    ({"sensitivity": {"inputs": {"boundary.left.velocity": {"distribution": "uniform", "bounds": [80.0, 40.0]}}}},
     "sensitivity.inputs.boundary.left.velocity.bounds", "lo < hi"),
    ({"sensitivity": {"inputs": {"configuration_energy.A": {"distribution": "log_uniform", "bounds": [0, 3e4]}}}},
     "sensitivity.inputs.configuration_energy.A.bounds", "0 < lo < hi"),
    ({"sensitivity": {"inputs": {"boundary.left.velocity": {"distribution": "normal", "mean": 60.0}}}},
     "sensitivity.inputs.boundary.left.velocity.sd", "a float > 0"),
    ({"sensitivity": {"inputs": {"boundary.left.velocity": {"distribution": "uniform", "bounds": [40, 80],
                                                            "sd": 3.0}}}},
     "sensitivity.inputs.boundary.left.velocity.sd", "no sd for distribution 'uniform'"),
    ({"sensitivity": {"inputs": {"boundary.left.velocity": {"distribution": "gamma", "bounds": [40, 80]}}}},
     "sensitivity.inputs.boundary.left.velocity.distribution", "one of 'uniform'"),
    ({"sensitivity": {"method": "morris", "inputs": {"boundary.left.velocity": {
        "distribution": "normal", "mean": 60.0, "sd": 5.0}}}},
     "sensitivity.inputs.boundary.left.velocity.distribution", "a bounded distribution with method 'morris'"),
    ({"sensitivity": {"microstructure": False, "inputs": {
        "boundary.left.velocity": {"distribution": "uniform", "bounds": [40, 80]}}}},
     "sensitivity.inputs", "at least two inputs or groups"),
    ({"sensitivity": {"model": "ishigami", "inputs": {"x1": {"distribution": "uniform", "bounds": [-3, 3]}}}},
     "sensitivity.inputs", "exactly 3 inputs and microstructure: false"),
    ({"porosity": None, **_sens()}, "sensitivity", "a porosity block with model 'solver'"),
    ({"sweep": {"grid.cells": [100, 200]}, **_sens()}, "sensitivity", "a study without a sweep block"),
]


@pytest.mark.parametrize("d, key_path, fragment", SENSITIVITY_CASES)
def test_sensitivity_block_errors_name_the_key(d, key_path, fragment):
    assert_error(errors_of(d), key_path, fragment)


def test_sensitivity_inputs_accept_the_study_keys_and_groups():
    """Any float key of the contract is an input (sigma included, promoted to the one-element list), the analytic
    models take free names, and a group names indices computed together."""
    cfg = config_from_dict({"sensitivity": {"T_ig": 650.0, "quantities": ["front_peak"], "inputs": {
        "porosity.sigma": {"distribution": "uniform", "bounds": [0.01, 0.05], "group": "bed"},
        "porosity.mean": {"distribution": "truncated_normal", "mean": 0.8, "sd": 0.02, "bounds": [0.75, 0.85],
                          "group": "bed"},
        "hotspot.energy_budget": {"distribution": "normal", "mean": 2000.0, "sd": 100.0},
        "model.compaction.tau": {"distribution": "log_uniform", "bounds": [1e-7, 1e-6]}}}})
    assert [spec.group for _, spec in cfg.sensitivity.inputs] == ["bed", "bed", None, None]
    assert cfg.sensitivity.T_ig == 650.0 and cfg.sensitivity.quantities == ("front_peak",)
    lin = config_from_dict({"sensitivity": {"model": "linear", "inputs": {"a": {"distribution": "uniform",
                                                                                "bounds": [0, 1]}}}})
    assert lin.sensitivity.inputs[0][0] == "a"
    assert_error(errors_of({"sensitivity": {"model": "linear", "quantities": ["peak_T_ps"], "inputs": {
        "a": {"distribution": "uniform", "bounds": [0, 1]}}}}), "sensitivity.quantities", "from y")
    assert_error(errors_of({}, ["sweep.sensitivity.N=[4, 8]"]), "sweep.sensitivity.N", "cannot be swept")
# The mlmc block (multilevel Monte Carlo, pipeline/mlmc/runs.py)
# --------------------------------------------------------------------------------------------------

MLMC_BLOCK = {"cells": [100, 200, 400], "quantities": {"peak_T_ps": 2.0}, "exceedance": {"front_probe": 0.05}}
PHYSICAL_BED = {"field": {"type": "white_noise", "grain_size": 1.0e-4}}


def test_mlmc_block_is_optional_and_absent_from_studies_without_it():
    """No mlmc block: Config.mlmc is None and the resolved config has no mlmc key (so the stage hashes and
    the config text of every existing study stay what they were)."""
    assert default_config().mlmc is None and "mlmc" not in default_config().to_dict()
    assert config_from_dict({"mlmc": None}).to_dict() == default_config().to_dict()


def test_mlmc_block_defaults_and_round_trip(tmp_path):
    cfg = config_from_dict({"mlmc": MLMC_BLOCK, "porosity": PHYSICAL_BED})
    m = cfg.mlmc
    assert m.cells == (100, 200, 400) and m.start_levels == 3 and m.initial_samples == 20
    assert m.quantities == (("peak_T_ps", 2.0),) and m.exceedance == (("front_probe", 0.05),)
    assert (m.smoothing_width, m.smoothing_rate, m.thresholds, m.seed) == (20.0, 1.0, None, None)
    path = tmp_path / "resolved.yaml"
    path.write_text(cfg.to_yaml())
    assert load_config(path) == cfg
    # overrides reach into the block; a null quantity is not estimated
    cfg = config_from_dict({"mlmc": MLMC_BLOCK, "porosity": PHYSICAL_BED}, ["mlmc.smoothing.width=5", "mlmc.quantities.front_probe=3",
                                                  "mlmc.quantities.peak_T_ps=null", "mlmc.thresholds=[600, 650]"])
    assert cfg.mlmc.quantities == (("front_probe", 3.0),) and cfg.mlmc.smoothing_width == 5.0
    assert cfg.mlmc.smoothing_rate == 1.0 and cfg.mlmc.thresholds == (600.0, 650.0)


@pytest.mark.parametrize("block, key_path, fragment", [
    ({"cells": [100, 200]}, "mlmc.cells", "at least 3 integers"),
    ({"cells": [100, 200, 300]}, "mlmc.cells", "each twice the previous"),
    ({"cells": [100.0, 200, 400]}, "mlmc.cells", "integers"),
    ({"start_levels": 4}, "mlmc.start_levels", "3..3"),
    ({"start_levels": 2}, "mlmc.start_levels", ">= 3"),
    ({"initial_samples": 1}, "mlmc.initial_samples", ">= 2"),
    ({"quantities": {"peak": 1.0}}, "mlmc.quantities.peak", "did you mean 'peak_T_ps'"),
    ({"quantities": {"peak_T_ps": 0.0}}, "mlmc.quantities.peak_T_ps", "RMSE > 0"),
    ({"exceedance": {"front_probe": 1.5}}, "mlmc.exceedance.front_probe", "< 1"),
    ({"exceedance": {"mean_rate_spacetime": 0.1}}, "mlmc.exceedance.mean_rate_spacetime", "unknown key"),
    ({"quantities": None, "exceedance": None}, "mlmc.quantities", "at least one target RMSE"),
    ({"thresholds": [650, 600]}, "mlmc.thresholds", "strictly increasing"),
    ({"smoothing": {"width": -1.0}}, "mlmc.smoothing.width", ">= 0"),
    ({"smoothing": 3}, "mlmc.smoothing", "a mapping"),
    ({"chunk_size": 0}, "mlmc.chunk_size", ">= 1"),
    ({"max_rounds": 0}, "mlmc.max_rounds", ">= 1"),
    ({"seed": -1}, "mlmc.seed", ">= 0"),
])
def test_mlmc_block_errors_name_the_key(block, key_path, fragment):
    errors = errors_of({"mlmc": {**MLMC_BLOCK, **block}, "porosity": PHYSICAL_BED})
    assert len(errors) == 1, errors
    assert_error(errors, key_path, fragment)


def test_mlmc_needs_a_physical_bed():
    """A per-cell field changes with the grid: the levels' coupled pairs would not share one bed's law."""
    errors = errors_of({"mlmc": MLMC_BLOCK})
    assert len(errors) == 1
    assert_error(errors, "mlmc", "physical bed", "per-cell field")


# --------------------------------------------------------------------------------------------------
# The key table (pipeline/config.py KEYS): one row per key, the owner of its type, bounds, unit, default
# and error text; design.md section 3 shows it
# --------------------------------------------------------------------------------------------------

DESIGN = Path(__file__).resolve().parents[1] / "docs" / "design.md"
#: CF spellings of the units of the table ("1": no unit; the inputs of a sensitivity study take their key's)
UNITS = {"1", "Pa", "J kg-1 K-1", "kg m-3", "J kg-1", "m", "s", "m s-1", "W m-1 K-1", "s-1", "K", "SI (the input's)"}


def _leaf_paths(node, prefix=""):
    """Dotted path -> value of every leaf of a nested dict."""
    out = {}
    for key, value in node.items():
        if isinstance(value, dict):
            out.update(_leaf_paths(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def test_every_key_of_paper_yaml_has_exactly_one_row_with_its_value():
    """A new key is one row of the table plus its line in configs/paper.yaml: a line without a row, or a
    row whose default is not the line's value, fails here."""
    paths = [row.path for row in KEYS]
    assert len(paths) == len(set(paths)), "a key path with two rows"
    paper = _leaf_paths(yaml_load(PAPER.read_text()))
    for path, value in paper.items():
        row = KEY_ROWS.get(path)
        assert row is not None and row.kind != "block", f"{path}: in configs/paper.yaml but no row"
        assert row.default == value and type(row.default) is type(value), (path, row.default, value)
    for row in KEYS:
        if row.path.split(".")[0] in DEFAULTS and row.default is not NO_DEFAULT:
            assert row.path in paper, f"{row.path}: a default ({row.default!r}) that configs/paper.yaml lacks"


def test_every_row_has_a_unit_an_expected_text_and_a_consistent_kind():
    for row in KEYS:
        assert row.unit in UNITS, (row.path, row.unit)
        assert row.expected and "\n" not in row.expected and not row.expected.startswith("expected"), row.path
        if row.kind in ("choice", "names"):
            assert row.choices, row.path
        if row.within is not None:
            assert row.within.key in KEY_ROWS and KEYS.index(KEY_ROWS[row.within.key]) < KEYS.index(row), row.path
        if row.required_if is not None or row.after:
            siblings = {r.name for r in KEYS if r.parent == row.parent}
            assert {row.required_if[0]} <= siblings if row.required_if else True, row.path
            assert set(row.after) <= siblings, row.path


def test_block_defaults_come_from_the_table():
    assert SENSITIVITY_DEFAULTS == {"method": "sobol", "model": "solver", "N": 64, "seed": None, "sigma_index": 0,
                                    "microstructure": True, "quantities": None, "T_ig": None, "chunk_size": 8,
                                    "confidence": 0.95, "resamples": 1000, "tolerance": 0.05, "levels": 4}
    assert MLMC_DEFAULTS == {"start_levels": 3, "initial_samples": 20, "thresholds": None,
                             "smoothing": {"width": 20.0, "rate": 1.0}, "chunk_size": 20, "max_rounds": 6, "seed": None}
    assert CONVERGENCE_DEFAULTS["mc_flows"] == ["kapila", "finite_rate"] and "convergence" not in _SCHEMA
    assert key_unit("boundary.left.velocity") == "m s-1" and key_unit("analysis.probe.front_window") == "m"
    assert key_unit("model.flow") == "1"


def test_design_md_key_table_is_the_generated_one():
    """docs/design.md section 3 holds key_table_markdown() between its markers (regenerate with
    ``python -c "from pipeline.config import key_table_markdown; print(key_table_markdown())"``)."""
    text = DESIGN.read_text()
    begin, end = "<!-- keys:begin -->\n", "<!-- keys:end -->"
    assert text.count(begin) == 1 and text.count(end) == 1
    assert text.split(begin, 1)[1].split(end, 1)[0] == key_table_markdown()


#: rows of the paper study whose bounds are the row's own (not relative to another key) and that a single
#: out-of-bounds value reaches: numbers with a bound, integers with choices, strings with choices
_BOUNDED = [row for row in KEYS if row.path.split(".")[0] in DEFAULTS and row.path in _leaf_paths(DEFAULTS)
            and (row.kind in ("float", "int") and (row.lo is not None or row.hi is not None or row.choices)
                 or row.kind == "choice")]


def _outside(row, data):
    """A value outside the row's bounds (or choices)."""
    if row.kind == "choice":
        word = data.draw(st.text(min_size=1, max_size=8))
        return word if word not in row.choices and word not in row.words else "?" + word
    if row.choices:
        return data.draw(st.integers(-10, 10).filter(lambda n: n not in row.choices))
    ends = [e for e in (("lo", row.lo), ("hi", row.hi)) if e[1] is not None]
    side, end = data.draw(st.sampled_from(ends))
    open_end = row.kind == "float" and (row.lo_open if side == "lo" else row.hi_open)  # an integer's lo is in
    step = data.draw(st.floats(0.0 if open_end else 1e-6, 1e6)) if row.kind == "float" else data.draw(
        st.integers(1, 1000))
    value = end - step if side == "lo" else end + step
    return int(value) if row.kind == "int" else float(value)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_property_a_value_outside_its_row_names_exactly_that_key(data):
    """Mutating one leaf of the paper study to a value outside its row's bounds gives a ConfigError with a line
    for exactly that dotted key (not a block above it, not a neighbour)."""
    row = data.draw(st.sampled_from(_BOUNDED))
    value = _outside(row, data)
    base = copy.deepcopy(DEFAULTS)
    node = base
    for key in row.path.split(".")[:-1]:
        node = node[key]
    node[row.name] = value
    with pytest.raises(ConfigError) as info:
        config_from_dict(base)
    named = [line.split(": ", 1)[0] for line in info.value.errors]
    assert row.path in named, (row.path, value, info.value.errors)
    line = info.value.errors[named.index(row.path)]
    assert line.startswith(f"{row.path}: expected ") and "got " in line, line
