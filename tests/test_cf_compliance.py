"""Every NetCDF product passes the CF checker (IOOS compliance-checker, CF 1.10) without any finding.

The checker runs offline: it ships its copy of the CF standard-name table.  A chunk file as run-chunk writes
it (netcdf.write_variables), a per-sigma product and the summary of a small run of the quick study, and a
deterministic run, are checked (one file of each schema); the test fails on any finding of any priority (high,
medium, low): e.g. a cell_methods naming an axis that was reduced away without a scalar coordinate of that name
(CF 7.3).  The checker runs with its per-variable coordinate lookups memoized (tests/cfcheck.py), which is checked
here to give the plain checker's findings on a broken file.
"""
import shutil
from pathlib import Path

import pytest

from cfcheck import findings

from pipeline.config import load_config
from pipeline.products.reduce import reduce_sigma
from pipeline.products.summary import summarize
from pipeline.run.netcdf import write_netcdf, write_variables
from pipeline.run.simulate import chunk_variables, deterministic_dataset

QUICK = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"

checker = pytest.importorskip("compliance_checker.runner")

SETS = ["monte_carlo.realizations=8", "monte_carlo.chunk_size=8", "time.output_interval=2.0e-6"]


@pytest.fixture(scope="module")
def netcdf_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cf")
    cfg = load_config(QUICK, SETS)
    products = []
    for s in range(len(cfg.porosity.sigma)):
        chunk = tmp / f"chunk_s{s}.nc"
        write_variables(chunk, *chunk_variables(cfg, s, 0), cfg.output.dtype)
        prod = tmp / f"sigma_{s}.nc"
        write_netcdf(reduce_sigma(cfg, s, [chunk]), prod, "float64")
        products.append(prod)
    files = [chunk, prod]  # the last sigma's: the schema of every sigma
    summary = tmp / "summary.nc"
    write_netcdf(summarize(cfg, products), summary, "float64")
    det = tmp / "deterministic.nc"
    write_netcdf(deterministic_dataset(load_config(QUICK, SETS + ["porosity=null"])), det)
    physical = tmp / "chunk_physical.nc"
    cfg = load_config(QUICK, SETS + ["porosity.field={type: exponential, correlation_length: 3.0e-4, "
                                     "grain_size: 1.0e-4}"])
    write_variables(physical, *chunk_variables(cfg, 0, 0), cfg.output.dtype)
    # the energy audit (docs/energy.md): its totals in a chunk, its fields and totals in a deterministic run
    audit_sets = SETS + ["model.flow=finite_rate", "hotspot.source=dissipation", "output.energy_audit=true"]
    cfg = load_config(QUICK, audit_sets)
    audited_chunk = tmp / "chunk_audit.nc"
    write_variables(audited_chunk, *chunk_variables(cfg, 0, 0), cfg.output.dtype)
    audited = tmp / "deterministic_audit.nc"
    write_netcdf(deterministic_dataset(load_config(QUICK, audit_sets + ["porosity=null"])), audited, "float64")
    return files + [summary, det, physical, audited_chunk, audited]


def test_products_have_no_cf_findings(netcdf_files, tmp_path):
    found = {f.name: findings(f, tmp_path) for f in netcdf_files}
    assert not any(found.values()), found


def test_the_memoized_checker_finds_what_the_checker_finds(netcdf_files, tmp_path):
    """A chunk file broken twice, a unit UDUNITS does not know (a per-variable check) and a cell_methods axis
    that is no longer among the variable's coordinates (CF 7.3, through the auxiliary-coordinate lookup the memo
    caches): the memoized checker reports both, and exactly the plain checker's findings."""
    import netCDF4

    broken = tmp_path / "broken.nc"
    shutil.copyfile(next(f for f in netcdf_files if f.name == "chunk_s1.nc"), broken)
    with netCDF4.Dataset(broken, "a") as nc:
        nc["x"].units = "not_a_unit"
        assert "time" in nc["T_ps_max"].cell_methods
        nc["T_ps_max"].coordinates = " ".join(c for c in nc["T_ps_max"].coordinates.split() if c != "time")
    memo = findings(broken, tmp_path)
    assert any("not_a_unit" in m for m in memo) and any("T_ps_max's cell_methods" in m for m in memo), memo
    assert memo == findings(broken, tmp_path, memoize=False)


def test_every_output_names_its_bed(netcdf_files):
    """grain_size and correlation_length in every file; the per-cell field of the quick (paper) preset says
    that its bed depends on the grid, the physical bed that it does not."""
    import xarray as xr

    for f in netcdf_files:
        with xr.open_dataset(f) as ds:
            a = ds.attrs
            assert {"grain_size", "correlation_length", "bed_depends_on_grid", "porosity_bed"} <= set(a), f.name
            if f.name == "chunk_physical.nc":
                assert a["grain_size"] == 1.0e-4 and a["correlation_length"] == 3.0e-4
                assert a["bed_depends_on_grid"] == 0 and "same bed on every grid" in a["porosity_bed"]
            elif f.name in ("deterministic.nc", "deterministic_audit.nc"):
                assert a["bed_depends_on_grid"] == 0 and a["grain_size"].startswith("none")
            else:
                assert a["bed_depends_on_grid"] == 1 and "depends on grid.cells" in a["porosity_bed"]
                assert a["grain_size"].startswith("none") and a["correlation_length"].startswith("none")


def test_reduced_axes_are_scalar_coordinates_of_the_variables_that_name_them(netcdf_files):
    """CF 7.3: "time: sum" in a chunk names a scalar coordinate time spanning the output times 0 ... t_end, and
    "realization: mean" in a product one spanning the realizations used; frame variables, which keep their t
    dimension, do not name the scalar time."""
    import netCDF4

    by_name = {f.name: f for f in netcdf_files}
    with netCDF4.Dataset(by_name["chunk_s1.nc"]) as nc:
        t = nc["t"][:]
        assert nc["time"].ndim == 0 and float(nc["time"][...]) == 0.5 * (t[0] + t[-1])
        assert "time" in nc["time_above"].coordinates.split() and "time" not in nc["T_ps"].coordinates.split()
    with netCDF4.Dataset(by_name["sigma_1.nc"]) as nc:
        used = nc["realization_ok"][:]
        assert float(nc["realization"][...]) == 0.5 * (used.min() + used.max())
        assert {"realization", "time"} <= set(nc["rate_time_integral"].coordinates.split())
        assert "time" not in nc["mean_T_ps"].coordinates.split()
