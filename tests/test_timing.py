"""A chunk job's time accounted phase by phase (`hotspots run-chunk --timing`, pipeline/run/timing.py), and the
chunk file written without xarray (netcdf.write_variables) being the file xarray writes."""
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from pipeline.perf.bench import FIXED_PHASES, OUTPUT_PHASES, SOLVE_PHASE
from pipeline.config import load_config
from pipeline.run.netcdf import write_netcdf, write_variables
from pipeline.run.simulate import chunk_variables

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.yaml"
# a small chunk of the paper study: 24 cells, 5 realizations, the whole 34 us
SETS = ["grid.cells=24", "monte_carlo.realizations=5", "monte_carlo.chunk_size=5", "porosity.sigma=[0.03]"]
HEAVY = ("xarray", "pandas", "dask", "matplotlib", "scipy.stats", "scipy.signal")
# run the CLI in this process and report, on the last stderr line, which heavy modules it imported
RUN_CLI = ("import json, sys; from pipeline.cli import main; rc = main(sys.argv[1:]); "
           f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)), file=sys.stderr); sys.exit(rc)")


def _structure(path):
    """Everything netCDF4 sees in a file: dimensions, global attributes with their types, and per variable
    (in file order) its dtype, dimensions, chunking, filters, attributes and data bytes."""
    with netCDF4.Dataset(path) as nc:
        out = {"dims": [(k, len(v)) for k, v in nc.dimensions.items()],
               "attrs": [(a, type(nc.getncattr(a)).__name__, str(nc.getncattr(a))) for a in nc.ncattrs()],
               "order": list(nc.variables)}
        for name, v in nc.variables.items():
            v.set_auto_mask(False)
            out[name] = (str(v.dtype), v.dimensions, v.chunking(), v.filters(),
                         [(a, repr(v.getncattr(a))) for a in v.ncattrs()], np.asarray(v[...]).tobytes())
    return out


@pytest.mark.parametrize("dtype, compress", [("float32", True), ("float64", False)])
def test_chunk_file_without_xarray_is_the_file_xarray_writes(tmp_path, dtype, compress):
    """write_variables (run-chunk) and write_netcdf of the same variables as an xarray Dataset give the same
    file as netCDF4 sees it (every dimension, attribute with its type, variable in order with its dtype,
    chunking, filters, _FillValue, `coordinates` attribute and data bytes), and xarray reads back identical
    Datasets.  A float field stored in the wrong dtype, a missing NaN fill value or coordinates attribute,
    another chunking or compression fails."""
    cfg = load_config(PAPER, SETS + [f"output.dtype={dtype}"])
    data, coords, attrs = chunk_variables(cfg, 0, 0)
    write_variables(tmp_path / "direct.nc", data, coords, attrs, dtype, compress=compress)
    write_netcdf(xr.Dataset(data, coords=coords, attrs=attrs), tmp_path / "xarray.nc", dtype, compress=compress)
    a, b = _structure(tmp_path / "direct.nc"), _structure(tmp_path / "xarray.nc")
    assert a.keys() == b.keys()
    for key in a:
        assert a[key] == b[key], key
    assert a["T_ps"][0] == dtype and a["T_ps"][3]["zlib"] is compress and a["steps"][0] == "int64"
    with xr.open_dataset(tmp_path / "direct.nc") as da, xr.open_dataset(tmp_path / "xarray.nc") as db:
        xr.testing.assert_identical(da.load(), db.load())
        assert set(da.coords) == {"x", "t", "T_ig", "realization", "sigma", "sigma_index", "time"}  # time: CF 7.3


def _run_chunk(out, *extra):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    args = ["run-chunk", str(PAPER), *sum((["-s", s] for s in SETS), []), "--sigma-index", "0", "--chunk", "0",
            "-o", str(out), *extra]
    r = subprocess.run([sys.executable, "-c", RUN_CLI, *args], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    assert r.returncode == 0, r.stderr[-2000:]
    return r, wall, cpu, json.loads(r.stderr.strip().splitlines()[-1])


def test_run_chunk_timing_accounts_for_the_job_and_changes_nothing(tmp_path):
    """`run-chunk --timing` prints one JSON object whose phases are disjoint parts of the process: their
    wall and CPU times add up to the reported totals, which do not exceed the process's own wall and CPU
    time measured from outside; the per-unit figures are those phases over the job's cells, steps and saved
    values; the solve without frames takes the same steps (they do not depend on the output times); and
    the file is the one the same job writes without --timing (every variable's bits).  Neither job imports
    xarray, pandas, dask or matplotlib.  Nested or double-counted phases, a figure normalised by the wrong
    count, or a timing mode that changes the output fails."""
    r, wall, cpu, heavy = _run_chunk(tmp_path / "timed.nc", "--timing")
    assert heavy == [], f"run-chunk imported {heavy}"
    rep = json.loads(r.stdout)
    ph = rep["phases"]
    assert set(FIXED_PHASES) | set(OUTPUT_PHASES) | {SOLVE_PHASE, "field sampling"} <= set(ph)
    assert all(p["wall_s"] >= 0 and p["cpu_s"] >= 0 for p in ph.values())
    assert rep["wall_s"] == pytest.approx(sum(p["wall_s"] for p in ph.values()), rel=1e-9)
    assert rep["cpu_s"] == pytest.approx(sum(p["cpu_s"] for p in ph.values()), rel=1e-9)
    assert rep["wall_s"] <= wall and rep["cpu_s"] <= cpu + 0.02  # rusage ticks vs process_time
    with xr.open_dataset(tmp_path / "timed.nc") as ds:
        steps = int(ds.steps.sum())
        assert (rep["cells"], rep["realizations"]) == (24, 5) and rep["steps"] == steps / 5
        assert rep["saved_values"] == 5 * ds.sizes["t"] * 24 * 5  # 4 output.fields + inflow_fraction
    assert rep["solve_ns_per_cell_step"] == pytest.approx(1e9 * ph[SOLVE_PHASE]["cpu_s"] / (24 * steps))
    assert rep["fixed_cpu_s"] == pytest.approx(sum(ph[n]["cpu_s"] for n in FIXED_PHASES))
    assert rep["output_ns_per_value"] == pytest.approx(
        1e9 * sum(ph[n]["cpu_s"] for n in OUTPUT_PHASES) / rep["saved_values"])
    assert rep["ns_per_cell_step"]["cpu"] == pytest.approx(1e9 * rep["cpu_s"] / (24 * steps))
    assert rep["extra"]["frame recording (solve minus a solve without frames)"]["same_steps"] is True
    z = rep["extra"]["zlib + shuffle (write minus an uncompressed write)"]
    assert z["bytes"] == (tmp_path / "timed.nc").stat().st_size < z["uncompressed_bytes"]
    assert not [p for p in tmp_path.iterdir() if p.name != "timed.nc"]  # the measurements left nothing

    r, _, _, heavy = _run_chunk(tmp_path / "plain.nc")
    assert heavy == [] and r.stdout == ""
    a, b = _structure(tmp_path / "timed.nc"), _structure(tmp_path / "plain.nc")
    for key in a:
        if key != "attrs":
            assert a[key] == b[key], key
    assert [x for x in a["attrs"] if x[0] not in ("history", "wall_time_s")] == \
        [x for x in b["attrs"] if x[0] not in ("history", "wall_time_s")]
