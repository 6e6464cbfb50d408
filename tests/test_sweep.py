"""Sweeps over config keys (design.md 3): validation, expansion, the workflow and the stacked summary."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.config import ConfigError, config_from_dict, load_config
from pipeline.run.netcdf import write_netcdf
from pipeline.workflow import SWEEP_FIGURES, Plan

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"


def _errors(sweep, base=None):
    with pytest.raises(ConfigError) as info:
        config_from_dict({**(base or {}), "sweep": sweep})
    return info.value.errors


@pytest.mark.parametrize("sweep, start, fragment", [
    ({"boundary.left.velocty": [40, 60]}, "sweep.boundary.left.velocty: ", "did you mean 'velocity'"),
    ({"grid.cels": [100]}, "sweep.grid.cels: ", "did you mean 'cells'"),
    ({"boundary.left.velocity": 40}, "sweep.boundary.left.velocity: ", "a non-empty list"),
    ({"boundary.left.velocity": []}, "sweep.boundary.left.velocity: ", "a non-empty list"),
    ({"boundary.left.velocity": [40, "fast"]}, "sweep.boundary.left.velocity[1]: ", "'fast'"),
    ({"grid.cells": [100, 2]}, "sweep.grid.cells[1]: ", "an integer >= 4, got 2"),
    ({"grid.cells": [100, 100.0]}, "sweep.grid.cells[1]: ", "100.0"),
    ({"grid.cells": [100, 100]}, "sweep.grid.cells[1]: ", "duplicate"),
    ({"time.t_end": [1.0e-5]}, "sweep.time.t_end[0]: ", "analysis.probe.t"),
    ({"porosity.sigma": [[0.01]]}, "sweep.porosity.sigma: ", "inner sweep"),
    ({"study": ["a", "b"]}, "sweep.study: ", "cannot be swept"),
    ({"boundary.left": [1]}, "sweep.boundary.left: ", "a block"),
    ({"mode": "zipped", "grid.cells": [100]}, "sweep.mode: ", "'product', 'zip'"),
    ({"mode": "zip", "grid.cells": [100, 200], "boundary.left.velocity": [40]}, "sweep: ", "equal length"),
    ([1, 2], "sweep: ", "a mapping"),
])
def test_bad_sweeps_name_the_key_and_the_element(sweep, start, fragment):
    errors = _errors(sweep)
    assert any(e.startswith(start) and fragment in e for e in errors), errors


def test_bad_sweep_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pipeline.cli", "check-config", str(QUICK), "-s",
                        "sweep.boundary.left.velocity=[40, x]"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().splitlines() == [
        "config error: sweep.boundary.left.velocity[1]: expected a float (m/s), required for a piston, got 'x'"]


def test_product_and_zip_expansion():
    cfg = config_from_dict({"sweep": {"boundary.left.velocity": [40, 60, 80], "grid.cells": [100, 200]}})
    points = cfg.points()
    assert [(p.boundary.left.velocity, p.grid.cells) for p in points] == [
        (40.0, 100), (40.0, 200), (60.0, 100), (60.0, 200), (80.0, 100), (80.0, 200)]
    assert all(p.sweep is None for p in points) and cfg.sweep.shape() == (3, 2)
    z = config_from_dict({"sweep": {"mode": "zip", "boundary.left.velocity": [40, 60], "grid.cells": [100, 200]}})
    assert [(p.boundary.left.velocity, p.grid.cells) for p in z.points()] == [(40.0, 100), (60.0, 200)]
    # the sweep is part of the resolved config and survives a round trip through YAML
    assert load_config_text(cfg.to_yaml()) == cfg


def load_config_text(text):
    from pipeline.config import yaml_load

    return config_from_dict(yaml_load(text))


def test_a_combination_can_fail_where_each_value_passes():
    errors = _errors({"time.t_end": [3.4e-5, 2.5e-5], "analysis.probe.t": [1.0e-5, 3.0e-5]})
    assert any(e.startswith("sweep: point 3 (time.t_end=2.5e-05, analysis.probe.t=3e-05): analysis.probe.t")
               for e in errors), errors


def test_plan_has_one_directory_per_point():
    p = Plan(load_config(QUICK, ["sweep.boundary.left.velocity=[40, 80]"]))
    assert p.point_dirs == ["results/quick/point_000", "results/quick/point_001"]
    assert "results/quick/products/summary.nc" in p.targets()
    assert Plan(load_config(QUICK)).point_dirs == ["results/quick"]


TINY_SWEEP = """\
study: tinysweep
grid: {length: 0.016, cells: 40}
time: {t_end: 34.0e-6, output_interval: 2.0e-6}
porosity: {mean: 0.8, sigma: [0.05], field: {type: white_noise}, bounds: [0.55, 0.99]}
monte_carlo: {realizations: 4, chunk_size: 4, seed: 20190624, max_failed_fraction: 0.05}
sweep: {boundary.left.velocity: [50, 70]}
"""
# what the tests read: the sweep's summary and figures and one point's figures (each point's summary comes
# with them); the second point's figures are the same rule on the other directory
TARGETS = (["results/tinysweep/products/summary.nc", "results/tinysweep/point_000/figures/fig4_means_vs_sigma.png"]
           + [f"results/tinysweep/figures/{name}" for name in SWEEP_FIGURES])


@pytest.fixture(scope="module")
def sweep_study(tmp_path_factory):
    work = tmp_path_factory.mktemp("sweep")
    (work / "sweep.yaml").write_text(TINY_SWEEP)
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory", str(work),
           "--cores", "2", *TARGETS, "--configfile", str(work / "sweep.yaml")]
    r = subprocess.run(cmd, env=env, cwd=work, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return work / "results" / "tinysweep"


def test_sweep_summary_stacks_every_point(sweep_study):
    out = sweep_study
    for n, v in enumerate((50.0, 70.0)):
        cfg = load_config(out / f"point_{n:03d}" / "config.yaml")
        assert cfg.boundary.left.velocity == v and cfg.sweep is None
    with xr.open_dataset(out / "products" / "summary.nc") as s:
        assert s.probe_exceedance.dims == ("boundary_left_velocity", "sigma", "T_ig")
        c = s["boundary_left_velocity"]
        assert c.values.tolist() == [50.0, 70.0]
        assert c.attrs["key_path"] == "boundary.left.velocity" and c.attrs["units"] == "m s-1"
        for name, var in s.variables.items():
            assert "units" in var.attrs, name
        assert s.attrs["preset"] == "paper" and "sweep:" in s.attrs["config"]
        for n in range(2):  # each point's summary, bit for bit
            with xr.open_dataset(out / f"point_{n:03d}" / "products" / "summary.nc") as p:
                np.testing.assert_array_equal(s.mean_T_ps_spacetime.isel(boundary_left_velocity=n).values,
                                              p.mean_T_ps_spacetime.values)
        # a faster piston compacts harder: hotter pore surfaces on average
        assert (s.mean_T_ps_spacetime.isel(boundary_left_velocity=1) >
                s.mean_T_ps_spacetime.isel(boundary_left_velocity=0)).all()
    for name in SWEEP_FIGURES:
        assert (out / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "point_000" / "figures" / "fig4_means_vs_sigma.png").exists()


def test_zip_sweep_summary_has_a_point_dimension(sweep_study, tmp_path):
    from pipeline.studies.sweep import summarize_sweep

    base = load_config(sweep_study / "point_000" / "config.yaml")
    cfg = config_from_dict({**base.to_dict(), "sweep": {"mode": "zip", "boundary.left.velocity": [70, 50]}})
    files = [sweep_study / f"point_{n:03d}" / "products" / "summary.nc" for n in range(2)]
    write_netcdf(summarize_sweep(cfg, files), tmp_path / "zip.nc", "float64")
    with xr.open_dataset(tmp_path / "zip.nc") as s:
        assert s.probe_exceedance.dims == ("point", "sigma", "T_ig")
        assert s["boundary_left_velocity"].dims == ("point",)
        assert s["boundary_left_velocity"].values.tolist() == [70.0, 50.0]
