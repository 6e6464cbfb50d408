"""Global sensitivity analysis (docs/sensitivity.md, pipeline/sensitivity/analysis.py): SALib's indices through the
study's code path (config block, design, chunk datasets, product) against closed forms, the microstructure
input's beds, the solver runs' independence of chunking and batching, and the workflow target."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.sensitivity import analysis as S
from pipeline.config import ConfigError, config_from_dict, load_config
from pipeline.run.netcdf import write_netcdf

ROOT = Path(__file__).resolve().parents[1]
PI = math.pi


def _product(cfg, tmp_path):
    """The product through chunk files, as the workflow makes it."""
    files = []
    for k in range(S.n_chunks(cfg)):
        f = tmp_path / f"chunk_{k}.nc"
        write_netcdf(S.chunk_dataset(cfg, k), f, "float64")
        files.append(f)
    return S.sensitivity_product(cfg, files), files


def _family_confidence(n_indices):
    """The confidence level of each interval that makes all ``n_indices`` intervals hold together with 95 %
    (Bonferroni): a single 95 % interval misses its closed form one time in twenty, so six or eight of them
    would fail together about one time in three."""
    return 1.0 - 0.05 / n_indices


def _within(ds, name, truth):
    """Every index within its interval of the closed form, and the intervals narrow enough to mean something."""
    est, conf = ds[name].values[:, 0], ds[f"{name}_conf"].values[:, 0]
    assert (conf < 0.1).all(), (name, conf)
    assert (np.abs(est - truth) <= conf).all(), (name, est, conf, truth)


# ------------------------------------------------------------------------------------------------
# Closed forms
# ------------------------------------------------------------------------------------------------


def test_ishigami_indices_are_within_their_intervals_of_the_closed_form(tmp_path):
    """Ishigami, a = 7, b = 0.1, x_i ~ U(-pi, pi): V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, V1 = (1 + b pi^4/5)^2/2,
    V2 = a^2/8, V13 = b^2 pi^8 (1/18 - 1/50) (Ishigami & Homma 1990; Saltelli et al. 2008).  Fails if a group's
    columns are crossed wrongly, the runs are out of the design's order, or the indices land on other inputs."""
    a, b = 7.0, 0.1
    inputs = {f"x{i}": {"distribution": "uniform", "bounds": [-PI, PI]} for i in (1, 2, 3)}
    cfg = config_from_dict({"study": "ishigami", "sensitivity": {
        "model": "ishigami", "microstructure": False, "N": 2048, "chunk_size": 700, "resamples": 500,
        "confidence": _family_confidence(6), "inputs": inputs}})
    ds, _ = _product(cfg, tmp_path)
    V = a * a / 8 + b * PI ** 4 / 5 + b * b * PI ** 8 / 18 + 0.5
    V1, V2, V13 = 0.5 * (1 + b * PI ** 4 / 5) ** 2, a * a / 8, b * b * PI ** 8 * (1 / 18 - 1 / 50)
    _within(ds, "S1", np.array([V1, V2, 0.0]) / V)
    _within(ds, "ST", np.array([V1 + V13, V2, V13]) / V)
    assert list(ds.input.values) == ["x1", "x2", "x3"] and int(ds.N.values[0]) == 2048
    assert int(ds.N_half.values[0]) == 1024 and ds.attrs["method"] == "sobol" and ds.attrs["config"]
    assert ds.sizes["run"] == 2048 * 5 and int(ds.n_failed) == 0


def _truncnorm_var(mu, sd, lo, hi):
    """Variance of N(mu, sd^2) truncated to [lo, hi] (Johnson, Kotz & Balakrishnan 1994, eq. 13.135)."""
    al, be = (lo - mu) / sd, (hi - mu) / sd
    phi = [math.exp(-t * t / 2) / math.sqrt(2 * PI) for t in (al, be)]
    Z = 0.5 * (math.erf(be / math.sqrt(2)) - math.erf(al / math.sqrt(2)))
    return sd * sd * (1 + (al * phi[0] - be * phi[1]) / Z - ((phi[0] - phi[1]) / Z) ** 2)


def test_linear_model_with_a_group_and_the_microstructure(tmp_path):
    """y = sum of the inputs + the bed's first standard normal: every index (first-order = total) is the input's
    share of the variance, from the closed-form variances of the four distributions (uniform (b - a)^2/12,
    log-uniform on [1, e]: (e^2 - 1)/2 - (e - 1)^2, normal sd^2, truncated normal) and 1 for the bed; the group
    {c, d} has the sum of their variances.  Fails if a distribution is mapped wrongly, a group is not swapped
    as a whole, or the runs that take the microstructure from B do not get B's bed."""
    e = math.e
    inputs = {"a": {"distribution": "uniform", "bounds": [0.0, 1.0]},
              "b": {"distribution": "log_uniform", "bounds": [1.0, e]},
              "c": {"distribution": "normal", "mean": 2.0, "sd": 0.5, "group": "cd"},
              "d": {"distribution": "truncated_normal", "mean": 0.0, "sd": 1.0, "bounds": [-1.0, 2.0], "group": "cd"}}
    cfg = config_from_dict({"study": "linear", "grid": {"cells": 8}, "sensitivity": {
        "model": "linear", "N": 1024, "chunk_size": 300, "resamples": 500, "confidence": _family_confidence(8),
        "inputs": inputs}})
    ds, _ = _product(cfg, tmp_path)
    var = np.array([1 / 12, (e * e - 1) / 2 - (e - 1) ** 2, 0.25 + _truncnorm_var(0.0, 1.0, -1.0, 2.0), 1.0])
    assert list(ds.input.values) == ["a", "b", "cd", "microstructure"]
    _within(ds, "S1", var / var.sum())
    _within(ds, "ST", var / var.sum())


def test_morris_elementary_effects_of_a_linear_model_are_exact(tmp_path):
    """Morris on y = a + b + c + z_0 with uniform inputs: a step along an input changes y by its width times the
    step, so mu* = the width and sigma = 0 exactly; a step along the microstructure swaps the bed, |z - z'| has
    mean 2/sqrt(pi), so mu* = (2/sqrt(pi))/Delta with Delta = p/(2(p - 1)).  sigma = 0 fails if a step along
    an input also changed the bed; the microstructure's mu* fails if its two beds were not independent."""
    widths = (1.0, 2.0, 4.0)
    inputs = {n: {"distribution": "uniform", "bounds": [0.0, w]} for n, w in zip("abc", widths)}
    cfg = config_from_dict({"study": "morris", "grid": {"cells": 4}, "sensitivity": {
        "method": "morris", "model": "linear", "N": 400, "levels": 4, "chunk_size": 150, "resamples": 500,
        "confidence": _family_confidence(1), "inputs": inputs}})
    ds, _ = _product(cfg, tmp_path)
    np.testing.assert_allclose(ds.mu_star.values[:3, 0], widths, rtol=1e-12)
    np.testing.assert_allclose(ds.sigma.values[:3, 0], 0.0, atol=1e-12)
    delta = 4 / (2 * 3)
    micro = ds.mu_star.values[3, 0]
    assert abs(micro - 2 / math.sqrt(PI) / delta) <= ds.mu_star_conf.values[3, 0] < 0.2, micro


# ------------------------------------------------------------------------------------------------
# The design and the microstructure's beds
# ------------------------------------------------------------------------------------------------


def _linear_cfg(N=8, **extra):
    inputs = {"a": {"distribution": "uniform", "bounds": [0.0, 1.0]},
              "b": {"distribution": "uniform", "bounds": [0.0, 1.0]}}
    return config_from_dict({"study": "beds", "grid": {"cells": 6}, "sensitivity": {
        "model": "linear", "N": N, "chunk_size": 3, "inputs": inputs, **extra}})


def test_the_first_half_of_the_design_is_the_design_of_half_the_samples():
    """The convergence check reads the indices at N/2 from the first N/2 base samples of the N design."""
    big, small = S.design(_linear_cfg(16)), S.design(_linear_cfg(8))
    assert big.block == small.block == 5
    np.testing.assert_array_equal(big.X[: small.X.shape[0]], small.X)


def test_rows_that_take_the_microstructure_from_b_get_bs_bed():
    """Row layout A, AB_a, AB_b, AB_micro, B per base sample: AB_micro and B share a bed, A and the AB_inputs
    share A's bed, and no two base samples share one."""
    cfg = _linear_cfg(8)
    dz = S.design(cfg)
    spec = S.run_spec(cfg)
    _, beds = S._runs(cfg, spec, dz, np.arange(dz.X.shape[0]))
    beds = np.array(beds).reshape(dz.n_blocks, dz.block, -1)
    for j in range(dz.n_blocks):
        A, ABa, ABb, ABm, B = beds[j]
        np.testing.assert_array_equal(ABm, B)
        np.testing.assert_array_equal(ABa, A)
        np.testing.assert_array_equal(ABb, A)
        assert not np.array_equal(A, B)
    firsts = beds[:, 0, 0]
    assert np.unique(firsts).size == dz.n_blocks


def test_a_correlated_bed_is_redrawn_until_inside_the_bounds():
    """A correlated field outside porosity.bounds is replaced by the next draw of its stream (the rejection law):
    with bounds that most draws leave, every bed's field is inside."""
    cfg = config_from_dict({"study": "corr", "grid": {"cells": 20}, "porosity": {
        "mean": 0.8, "sigma": [0.05], "field": {"type": "exponential", "correlation_length": 0.004},
        "bounds": [0.72, 0.88]}, "sensitivity": {"N": 4, "inputs": {
            "boundary.left.velocity": {"distribution": "uniform", "bounds": [50, 70]}}}})
    run_cfg = S.sample_config(cfg, {}, 0)
    redrawn = 0
    for block in range(8):
        first = S.bed_normals(cfg, block, 0.25, None)  # the stream's first draw, no rejection
        z = S.bed_normals(cfg, block, 0.25, run_cfg)
        alpha, inside = S.field_from_normals(run_cfg, z)
        assert inside and alpha.min() >= 0.72 and alpha.max() <= 0.88
        if S.field_from_normals(run_cfg, first)[1]:
            np.testing.assert_array_equal(z, first)
        else:
            redrawn += 1
    assert redrawn > 0


# ------------------------------------------------------------------------------------------------
# Solver runs
# ------------------------------------------------------------------------------------------------

TINY = {"study": "tiny", "model": {"flow": "finite_rate"}, "grid": {"cells": 24},
        "time": {"t_end": 8.0e-6, "output_interval": 1.0e-6},
        "analysis": {"T_ig": [330.0, 400.0], "probe": {"t": 6.0e-6, "front_window": 1.0e-3}},
        "porosity": {"mean": 0.8, "sigma": [0.02], "field": {"type": "white_noise"}, "bounds": [0.55, 0.99]}}


@pytest.fixture(scope="module")
def tiny_cfg():
    return config_from_dict({**TINY, "sensitivity": {"N": 4, "chunk_size": 2, "T_ig": 330.0, "inputs": {
        "boundary.left.velocity": {"distribution": "uniform", "bounds": [40.0, 80.0]}}}})


def test_solver_runs_do_not_depend_on_chunks_or_batches(tiny_cfg):
    """The same bits from chunks of 2 base samples (the runs of a base sample that share a config in one batch,
    with the mean bed as one more lane) and from every run alone; the quantities are those of the run's own
    config (a different piston velocity gives a different peak)."""
    ds = xr.concat([S.chunk_dataset(tiny_cfg, k) for k in range(S.n_chunks(tiny_cfg))], "run")
    spec = S.run_spec(tiny_cfg)
    dz = S.design(tiny_cfg)
    values, beds = S._runs(tiny_cfg, spec, dz, np.arange(dz.X.shape[0]))
    from pipeline.rare import study as rare_study

    rare_study._FRONT_LEVEL.clear()  # every front level from a run of its own below
    alone = np.concatenate([S.evaluate_runs(tiny_cfg, spec, values[i:i + 1], beds[i:i + 1])[0]
                            for i in range(len(beds))])
    np.testing.assert_array_equal(ds["values"].values, alone)
    assert (ds.status.values == 0).all() and np.isfinite(alone).all()
    assert (alone[:, 2] > 0).any()  # residence above 330 K exists
    assert np.unique(alone[:, 0]).size == alone.shape[0]  # every run has its own velocity or bed


def test_the_mean_bed_lane_gives_the_front_level_of_its_own_run(tiny_cfg):
    from pipeline.rare import study as rare_study

    run_cfg = S.sample_config(tiny_cfg, {"boundary.left.velocity": 55.0}, 0)
    rare_study._FRONT_LEVEL.clear()
    fields = np.full((run_cfg.grid.cells, 3), 0.8) + 0.01 * np.random.default_rng(3).standard_normal((24, 3))
    with_lane = rare_study.evaluate_fields(run_cfg, fields, with_mean_bed=True)
    level_lane = rare_study._FRONT_LEVEL.pop(run_cfg.to_yaml())
    alone = rare_study.evaluate_fields(run_cfg, fields)
    assert rare_study.front_level(run_cfg) == level_lane
    for k in ("T_ps_max", "front_probe", "rate_integral", "residence_time", "status"):
        np.testing.assert_array_equal(with_lane[k], alone[k])


# ------------------------------------------------------------------------------------------------
# Product errors and the command line
# ------------------------------------------------------------------------------------------------


def test_product_refuses_missing_and_foreign_chunks(tmp_path):
    cfg = _linear_cfg(8)
    _, files = _product(cfg, tmp_path)
    with pytest.raises(ValueError, match="runs of the study"):
        S.sensitivity_product(cfg, files[:-1])
    other = _linear_cfg(8, seed=5)
    with pytest.raises(ValueError, match="not a chunk of this sensitivity study"):
        S.sensitivity_product(other, files)
    with pytest.raises(ValueError, match="already read"):
        S.sensitivity_product(cfg, files + files[:1])


def _run(*args, cwd=None):
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return subprocess.run(list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


ISHIGAMI_STUDY = """\
study: ishigami
sensitivity:
  model: ishigami
  microstructure: false
  N: 64
  chunk_size: 32
  inputs:
    x1: {distribution: uniform, bounds: [-3.141592653589793, 3.141592653589793]}
    x2: {distribution: uniform, bounds: [-3.141592653589793, 3.141592653589793]}
    x3: {distribution: uniform, bounds: [-3.141592653589793, 3.141592653589793]}
"""


def test_snakemake_sensitivity_target_end_to_end_and_rerun_safe(tmp_path):
    """`snakemake sensitivity` with a study file: chunk jobs, the product with the contract's variables and global
    attributes, the figure; a second run has nothing to do; the product equals the library's."""
    (tmp_path / "ish.yaml").write_text(ISHIGAMI_STUDY)
    cmd = [sys.executable, "-m", "snakemake", "sensitivity", "--snakefile", str(ROOT / "Snakefile"), "--directory",
           str(tmp_path), "--cores", "2", "--configfile", str(tmp_path / "ish.yaml")]
    r = _run(*cmd, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    out = tmp_path / "results" / "ishigami"
    assert sorted(p.name for p in (out / "sensitivity").iterdir()) == ["chunk_0.nc", "chunk_1.nc"]
    assert (out / "figures" / "sensitivity.png").stat().st_size > 10_000
    with xr.open_dataset(out / "products" / "sensitivity.nc") as ds:
        for name in ("S1", "S1_conf", "ST", "ST_conf", "converged", "S1_half", "ST_half"):
            assert ds[name].dims == ("input", "quantity"), name
        assert int(ds.N.values[0]) == 64 and ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["preset"] == "paper"
        (stage,) = (out / "stages").glob("sensitivity-*.yaml")
        cfg = load_config(stage)
        ref, _ = _product(cfg, tmp_path)
        for name in ("S1", "S1_conf", "ST", "ST_conf", "values"):
            np.testing.assert_array_equal(ds[name].values, ref[name].values)
    again = _run(*cmd, "-n", cwd=tmp_path)
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr, again.stdout[-2000:]


def test_snakemake_sensitivity_without_a_study_file_runs_configs_sensitivity_yaml(tmp_path):
    """The default sensitivity study is configs/sensitivity.yaml, with --config overrides merged on top."""
    cmd = [sys.executable, "-m", "snakemake", "sensitivity", "-n", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(tmp_path), "--cores", "1", "--config",
           'set=["sensitivity.N=4", "sensitivity.chunk_size=2", "grid.cells=100"]']
    r = _run(*cmd, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    text = r.stdout + r.stderr
    assert "sensitivity_chunk" in text and "sensitivity_warmup" in text and "stage_file" in text
    assert not (tmp_path / "results").exists()  # a dry run writes nothing, not even the stage files
    from pipeline.workflow import DEFAULT_SENSITIVITY, resolved_config

    cfg = resolved_config({"set": ["sensitivity.N=4", "sensitivity.chunk_size=2", "grid.cells=100"]},
                          DEFAULT_SENSITIVITY)
    assert cfg.grid.cells == 100 and cfg.sensitivity.N == 4 and S.n_chunks(cfg) == 2
    assert cfg.sensitivity.inputs == load_config(ROOT / "configs" / "sensitivity.yaml").sensitivity.inputs


def test_cli_bad_input_exits_2(tmp_path):
    (tmp_path / "ish.yaml").write_text(ISHIGAMI_STUDY)
    r = _run("hotspots", "sensitivity-chunk", str(tmp_path / "ish.yaml"), "--chunk", "7", "-o",
             str(tmp_path / "c.nc"))
    assert r.returncode == 2 and "--chunk: expected 0..1, got 7" in r.stderr and not (tmp_path / "c.nc").exists()
    r = _run("hotspots", "sensitivity-product", str(ROOT / "configs" / "quick.yaml"), "-o", str(tmp_path / "s.nc"),
             str(tmp_path / "ish.yaml"))
    assert r.returncode == 2 and "no sensitivity block" in r.stderr


def test_the_full_study_preset_is_valid():
    cfg = load_config(ROOT / "configs" / "sensitivity.yaml")
    s = cfg.sensitivity
    assert cfg.model.flow == "finite_rate" and cfg.grid.cells == 800 and s.method == "sobol"
    keys = [k for k, _ in s.inputs]
    assert {"model.compaction.mu_acc", "configuration_energy.A", "boundary.left.velocity"} <= set(keys)
    mu = dict(s.inputs)["model.compaction.mu_acc"]
    assert mu.distribution == "log_uniform" and mu.bounds == pytest.approx((0.3 / 3, 0.3 * 3))
    assert dict(s.inputs)["boundary.left.velocity"].bounds == (40.0, 80.0) and s.microstructure
    with pytest.raises(ConfigError):
        load_config(ROOT / "configs" / "sensitivity.yaml", ["sensitivity.N=1000"])


def test_the_product_and_chunk_files_pass_the_cf_checker(tmp_path):
    """sensitivity.nc and a chunk file carry no CF 1.10 error-level finding (IOOS compliance-checker, offline)."""
    pytest.importorskip("compliance_checker.runner")
    from cfcheck import findings

    ds, files = _product(_linear_cfg(8), tmp_path)
    write_netcdf(ds, tmp_path / "sensitivity.nc", "float64")
    for path in (tmp_path / "sensitivity.nc", files[0]):
        assert not findings(path, tmp_path, ("high_priorities",)), path


def test_a_physical_bed_has_one_normal_per_grain():
    """With porosity.field.grain_size the bed's normals are one per grain (pipeline.run.fields.field_normals), and its
    field has one value per cell: 16 grains of 1 mm on the 16 mm bed, 24 cells."""
    cfg = config_from_dict({**TINY, "porosity": {**TINY["porosity"], "field": {"type": "white_noise",
                                                                               "grain_size": 1.0e-3}},
                            "sensitivity": {"N": 4, "inputs": {
                                "boundary.left.velocity": {"distribution": "uniform", "bounds": [40.0, 80.0]}}}})
    run_cfg = S.sample_config(cfg, {"boundary.left.velocity": 60.0}, 0)
    z = S.bed_normals(cfg, 0, 0.5, run_cfg)
    assert z.size == S.n_normals(run_cfg) == 16
    alpha, inside = S.field_from_normals(run_cfg, z)
    assert alpha.shape == (24,) and inside
    q, status = S.evaluate_realization(cfg, S.run_spec(cfg), [60.0], z)
    assert status == 0 and np.isfinite(q).all()
    with pytest.raises(ValueError, match="expected 16 standard normals"):
        S.evaluate_realization(cfg, S.run_spec(cfg), [60.0], np.zeros(24))
