"""Multilevel Monte Carlo on the solver (pipeline.mlmc.runs) and through Snakemake, on grids of 16 / 32 / 64 cells.

Checks: the two members of a coupled pair are the cell averages of one physical bed; level files do not depend
on how the samples are cut into files; the plain reference runs the study's own beds (against the ordinary
chunk path); the product's estimates are the telescoping sums of the level files' values, recomputed here from
the file variables with the smoothed indicator written out; the rounds; and `snakemake mlmc` end to end, rerun-
safe, with the same bits as a direct computation cut into other files.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from pipeline.mlmc import runs as mr
from pipeline.config import config_from_dict
from pipeline.run.netcdf import write_netcdf

ROOT = Path(__file__).resolve().parents[1]
STUDY = {
    "study": "mlmc_test",
    "porosity": {"sigma": [0.02, 0.05], "field": {"type": "white_noise", "grain_size": 1.0e-4}},
    "mlmc": {"cells": [16, 32, 64], "initial_samples": 4, "chunk_size": 3,
             "quantities": {"peak_T_ps": 40.0, "mean_time_above": 1.0e-5}, "exceedance": {"front_probe": 0.4},
             "thresholds": [400.0, 450.0], "smoothing": {"width": 30.0, "rate": 1.0}, "max_rounds": 3},
}


@pytest.fixture(scope="module")
def cfg():
    return config_from_dict(STUDY)


@pytest.fixture(scope="module")
def files(cfg, tmp_path_factory):
    """Level files of sigma index 1: 4 samples per level, level 1 cut into two files."""
    d = tmp_path_factory.mktemp("levels")
    out = []
    for level, cuts in ((0, [(0, 4)]), (1, [(0, 3), (3, 4)]), (2, [(0, 4)])):
        for a, b in cuts:
            out.append(d / f"l{level}_{a}_{b}.nc")
            write_netcdf(mr.level_dataset(cfg, 1, level, a, b - a), out[-1], "float64")
    return out


def test_coupled_members_are_averages_of_one_bed(cfg):
    for level in (1, 2):
        fine, coarse = mr.coupled_fields(cfg, 1, level, [0, 1, 5])
        assert fine.shape == (cfg.mlmc.cells[level], 3) and coarse.shape == (cfg.mlmc.cells[level - 1], 3)
        # grid l-1's cells are unions of two cells of grid l: the exact averages agree to round-off
        np.testing.assert_allclose(coarse, 0.5 * (fine[0::2] + fine[1::2]), rtol=0, atol=1e-15)
    # the levels' beds are independent: sample 0 of level 1 is not sample 0 of level 2 (nor a plain realization)
    f1, _ = mr.coupled_fields(cfg, 1, 1, [0])
    _, c2 = mr.coupled_fields(cfg, 1, 2, [0])
    assert not np.allclose(f1, c2)
    assert mr.sample_realization(1, 0) != mr.sample_realization(2, 0) > 2 ** 32


def test_level_files_do_not_depend_on_the_cut(cfg, files):
    whole = mr.level_dataset(cfg, 1, 1, 0, 4)
    parts = [xr.load_dataset(f) for f in files if f.name.startswith("l1_")]
    for v in whole.data_vars:
        if whole[v].dims[:1] == ("sample",):
            cut = np.concatenate([p[v].values for p in parts])
            assert cut.tobytes() == whole[v].values.tobytes(), v


def test_plain_reference_runs_the_study_beds_on_the_finest_grid(cfg):
    """The plain realizations' peak T_ps equals the maximum of T_ps_max of the ordinary Monte Carlo chunk of
    the same study on 64 cells (its own beds and frames)."""
    from pipeline.run.simulate import chunk_dataset

    study = config_from_dict({**STUDY, "grid": {"length": 0.016, "cells": 64},
                              "monte_carlo": {"realizations": 3, "chunk_size": 3}})
    chunk = chunk_dataset(study, 1, 0)
    plain = mr.level_dataset(cfg, 1, None, 0, 3, plain=True)
    np.testing.assert_array_equal(plain.peak_T_ps_fine.values, chunk.T_ps_max.values.max(axis=1))
    assert np.isnan(plain.peak_T_ps_coarse.values).all() and int(plain.attrs["level"]) == 2


def _G(u):
    """The biweight's integral, written out: 0 below -1, 1 above 1."""
    u = np.asarray(u, float)
    inner = 0.5 + 15.0 / 16.0 * (u - 2.0 * u ** 3 / 3.0 + u ** 5 / 5.0)
    return np.where(u <= -1, 0.0, np.where(u >= 1, 1.0, inner))


def test_product_is_the_telescoping_sum_of_the_level_files(cfg, files, tmp_path):
    # the product needs every sigma: sigma index 0 gets its own (one file per level)
    extra = []
    for level in range(3):
        extra.append(tmp_path / f"s0_l{level}.nc")
        write_netcdf(mr.level_dataset(cfg, 0, level, 0, 4), extra[-1], "float64")
    ds = mr.mlmc_product(cfg, list(files) + extra)
    assert ds.peak_T_ps.dims == ("sigma",) and ds.peak_T_ps_level_var.dims == ("sigma", "level")
    assert ds.exceedance_front_probe.dims == ("sigma", "T_ig") and ds.mean_time_above.dims == ("sigma", "T_ig")
    assert ds.exceedance_front_probe_level_mean.dims == ("sigma", "level", "T_ig")
    lv = [xr.concat([xr.load_dataset(f) for f in files if f.name.startswith(f"l{level}_")], dim="sample",
                    data_vars="all")
          for level in range(3)]
    T = np.array([400.0, 450.0])
    peak = sum(np.mean(d.peak_T_ps_fine.values - (d.peak_T_ps_coarse.values if l else 0)) for l, d in enumerate(lv))
    assert ds.peak_T_ps.sel(sigma=0.05).item() == pytest.approx(peak, rel=1e-13)
    tab = sum(np.mean(d.mean_time_above_fine.values - (d.mean_time_above_coarse.values if l else 0), axis=0)
              for l, d in enumerate(lv))
    np.testing.assert_allclose(ds.mean_time_above.sel(sigma=0.05).values, tab, rtol=1e-12)
    exc = np.zeros(2)
    for l, d in enumerate(lv):
        f = _G((d.front_probe_fine.values[:, None] - T) / (30.0 * 2.0 ** -l))
        c = _G((d.front_probe_coarse.values[:, None] - T) / (30.0 * 2.0 ** -(l - 1))) if l else 0.0
        exc += np.mean(f - c, axis=0)
    np.testing.assert_allclose(ds.exceedance_front_probe.sel(sigma=0.05).values, exc, rtol=0, atol=1e-13)
    # per-level variance of the correction and sampling error
    v1 = np.var(lv[1].peak_T_ps_fine.values - lv[1].peak_T_ps_coarse.values, ddof=1)
    assert ds.peak_T_ps_level_var.sel(sigma=0.05, level=1).item() == pytest.approx(v1, rel=1e-12)
    se = np.sqrt(sum(np.var(d.peak_T_ps_fine.values - (d.peak_T_ps_coarse.values if l else 0), ddof=1) / 4
                     for l, d in enumerate(lv)))
    assert ds.peak_T_ps_std_error.sel(sigma=0.05).item() == pytest.approx(se, rel=1e-12)
    assert ds.n_samples.sel(sigma=0.05).values.tolist() == [4, 4, 4]
    assert (ds.work_per_sample.values[:, 1:] > ds.work_per_sample.values[:, :-1]).all()
    assert ds.attrs["preset"] and "config" in ds.attrs


def test_rounds(cfg, files):
    plan0 = mr.plan_round(cfg, 1, 0, None, [])
    assert plan0["targets"] == [4, 4, 4] and plan0["ranges"][1] == [[0, 3], [3, 4]]
    plan1 = mr.plan_round(cfg, 1, 1, plan0, [str(f) for f in files])
    assert len(plan1["targets"]) == 3 and all(t >= 4 for t in plan1["targets"])
    assert mr.plan_round(cfg, 1, 1, plan0, [str(f) for f in files]) == plan1  # deterministic
    # a round keeps the files it has and adds the new samples after them, cut at the multiples of chunk_size
    assert mr.chunk_ranges(4, 11, 3) == [(4, 6), (6, 9), (9, 11)]
    for level in range(3):
        new = [list(r) for r in mr.chunk_ranges(4, plan1["targets"][level], 3)]
        assert plan1["ranges"][level] == plan0["ranges"][level] + new
    assert mr.plan_files("R", plan0)[:3] == ["R/mlmc/sigma_1/level_0/samples_0_3.nc",
                                             "R/mlmc/sigma_1/level_0/samples_3_4.nc",
                                             "R/mlmc/sigma_1/level_1/samples_0_3.nc"]
    done = dict(plan1, done=True)
    assert mr.plan_round(cfg, 1, 2, done, []) == dict(done, round=2)
    with pytest.raises(ValueError):
        mr.plan_round(cfg, 1, 2, plan0, [])  # not the previous round's plan


def _snakemake(work, config, *extra):
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory", str(work),
           "--cores", "2", "--configfile", str(config), *extra, "--", "mlmc"]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)


def test_snakemake_mlmc_end_to_end_rerun_safe_and_bit_reproducible(tmp_path):
    """`snakemake mlmc` on one sigma: the product exists, a second call has nothing to do, and its estimates
    are bit-identical to the product of the same samples computed here and cut into files of another size."""
    study = {**STUDY, "porosity": {**STUDY["porosity"], "sigma": [0.05]},
             "mlmc": {**STUDY["mlmc"], "chunk_size": 4, "max_rounds": 2}}
    config = tmp_path / "study.yaml"
    config.write_text(yaml.safe_dump(study))
    work = tmp_path / "work"
    r = _snakemake(work, config)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    out = work / "results" / "mlmc_test"
    product = xr.load_dataset(out / "products" / "mlmc.nc")
    assert (out / "figures" / "mlmc.png").stat().st_size > 0
    again = _snakemake(work, config, "-n")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr, again.stdout[-2000:]
    # the same samples, other files: chunk_size 3
    cfg = config_from_dict(study)
    plan = yaml.safe_load((out / "mlmc" / "sigma_0" / "round_1.yaml").read_text())
    other = []
    for level, n in enumerate(plan["targets"]):
        for a, b in mr.chunk_ranges(0, n, 3):
            other.append(tmp_path / f"o_{level}_{a}.nc")
            write_netcdf(mr.level_dataset(cfg, 0, level, a, b - a), other[-1], "float64")
    direct = mr.mlmc_product(cfg, other)
    for v in ("peak_T_ps", "peak_T_ps_std_error", "mean_time_above", "exceedance_front_probe",
              "exceedance_front_probe_level_var", "work_per_sample", "n_samples", "converged"):
        assert product[v].values.tobytes() == direct[v].values.tobytes(), v


def test_level_file_and_product_have_no_cf_errors(cfg, files, tmp_path):
    pytest.importorskip("compliance_checker.runner")
    from cfcheck import findings

    extra = []
    for level in range(3):
        extra.append(tmp_path / f"s0_l{level}.nc")
        write_netcdf(mr.level_dataset(cfg, 0, level, 0, 3), extra[-1], "float64")
    product = tmp_path / "mlmc.nc"
    write_netcdf(mr.mlmc_product(cfg, list(files) + extra), product, "float64")
    for f in (files[1], product):
        assert not findings(f, tmp_path, ("high_priorities",)), f.name
