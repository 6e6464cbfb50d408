"""The quick study end to end through Snakemake, chunk invariance, resume after a lost chunk (design.md 6)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import slurm_study

from pipeline.config import load_config
from pipeline.products.reduce import reduce_sigma
from pipeline.run.netcdf import write_netcdf
from pipeline.run.simulate import chunk_dataset
from pipeline.workflow import FIGURES

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
PROB_VARS = ("exceedance", "probe_exceedance", "front_exceedance", "pooled_exceedance", "fraction_any_above",
             "probe_kde_exceedance", "front_kde_exceedance", "probe_offset_exceedance")


def _snakemake(workdir, *extra):
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
           "--cores", "2", "--configfile", str(QUICK), *extra]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    work = tmp_path_factory.mktemp("quick")
    r = _snakemake(work)
    assert r.returncode == 0, r.stderr[-3000:]
    return work / "results" / "quick"


def _check_product(ds):
    for name, v in ds.variables.items():
        assert "units" in v.attrs, f"{name} has no units"
    for name in PROB_VARS:
        if name in ds:
            v = ds[name].values
            v = v[np.isfinite(v)]
            assert ((v >= 0) & (v <= 1)).all(), name
            if f"{name}_lo" in ds:
                lo, hi, est = ds[f"{name}_lo"].values, ds[f"{name}_hi"].values, ds[name].values
                ok = np.isfinite(lo) & np.isfinite(hi)
                assert (lo[ok] <= est[ok] + 1e-12).all() and (est[ok] <= hi[ok] + 1e-12).all(), name
    assert ds.attrs["preset"] and "config" in ds.attrs


def test_quick_study_products(quick_study):
    out = quick_study
    cfg = load_config(QUICK)
    for s in range(len(cfg.porosity.sigma)):
        for c in range(cfg.n_chunks()):
            with xr.open_dataset(out / f"sigma_{s}" / f"chunk_{c}.nc") as ds:
                _check_product(ds)
                assert ds.T_ps.dims == ("realization", "x", "t") and ds.T_ps.dtype == np.float32
        with xr.open_dataset(out / "products" / f"sigma_{s}.nc") as ds:
            _check_product(ds)
            assert int(ds.n_realizations) == cfg.monte_carlo.realizations
    with xr.open_dataset(out / "products" / "summary.nc") as s:
        _check_product(s)
        assert s.sizes["sigma"] == len(cfg.porosity.sigma)
        # the paper's qualitative claims that even a smoke study shows: rate grows with sigma, T_ps barely moves
        assert float(s.mean_rate_spacetime[-1]) > float(s.mean_rate_spacetime[0])
        assert abs(float(s.mean_T_ps_spacetime[-1] / s.mean_T_ps_spacetime[0]) - 1) < 0.1
    for name in FIGURES:
        png = out / "figures" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_resume_recomputes_only_the_missing_chunk(quick_study, tmp_path):
    """The state a run killed during the fan-out leaves (one chunk missing, no products yet): the same command
    recomputes that chunk and what depends on it, leaves finished chunks alone, and gives identical products."""
    work = quick_study.parent.parent
    lost = quick_study / "sigma_1" / "chunk_0.nc"
    keep = quick_study / "sigma_0" / "chunk_0.nc"
    summary_before = xr.load_dataset(quick_study / "products" / "summary.nc")
    mtime_keep = keep.stat().st_mtime_ns
    lost.unlink()
    shutil.rmtree(quick_study / "products")
    shutil.rmtree(quick_study / "figures")
    r = _snakemake(work)
    assert r.returncode == 0, r.stderr[-3000:]
    assert keep.stat().st_mtime_ns == mtime_keep
    assert lost.exists()
    summary_after = xr.load_dataset(quick_study / "products" / "summary.nc")
    for v in summary_before.data_vars:
        np.testing.assert_array_equal(summary_before[v].values, summary_after[v].values, err_msg=v)


def test_chunk_size_does_not_change_any_realization_or_product(tmp_path):
    """Chunk sizes 7 and 25: identical values for every realization (seeds per (sigma, realization)) and
    bit-identical per-sigma products."""
    sets = ["monte_carlo.realizations=25", "grid.cells=60", "time.t_end=12.0e-6", "time.output_interval=2.0e-6",
            "analysis.probe.t=6.0e-6"]
    products = []
    for size in (25, 7):
        cfg = load_config(QUICK, sets + [f"monte_carlo.chunk_size={size}"])
        files = []
        for c in range(cfg.n_chunks()):
            files.append(tmp_path / f"size{size}_chunk{c}.nc")
            write_netcdf(chunk_dataset(cfg, 1, c), files[-1])
        products.append(tmp_path / f"product_{size}.nc")
        write_netcdf(reduce_sigma(cfg, 1, files), products[-1], "float64")
        if size == 25:
            big = xr.load_dataset(files[0])
    small = xr.concat([xr.load_dataset(tmp_path / f"size7_chunk{c}.nc") for c in range(4)], dim="realization")
    for v in ("alpha_s", "p", "T_ps", "rate", "time_above", "longest_above", "T_ps_max", "status", "steps",
              "alpha_s_initial", "rejections"):
        np.testing.assert_array_equal(big[v].values, small[v].values, err_msg=v)
    a, b = xr.load_dataset(products[0]), xr.load_dataset(products[1])
    for v in a.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)


def _same_bits(a_root, b_root):
    """Every NetCDF file under a_root has a twin under b_root with bit-identical numeric variables and the
    same resolved config."""
    files = sorted(p.relative_to(a_root) for p in Path(a_root).rglob("*.nc"))
    assert files
    for f in files:
        a, b = xr.load_dataset(Path(a_root) / f), xr.load_dataset(Path(b_root) / f)
        assert set(a.variables) == set(b.variables), f
        for v in a.variables:
            x, y = a[v].values, b[v].values
            if x.dtype.kind in "fiub":
                assert x.shape == y.shape and x.tobytes() == y.tobytes(), f"{f}: {v}"
        assert a.attrs["config"] == b.attrs["config"], f
    return len(files)


def test_quick_study_on_a_slurm_cluster_is_bit_identical(quick_study, request):
    """The quick study through a real one-node SLURM cluster (.ci/slurm-up.sh) with profiles/slurm gives the
    same bits as the local --cores 2 run.  The SLURM run starts when the session's tests are collected
    (tests/slurm_study.py: it mostly waits on SLURM, so it waits beside the other tests); this test waits for it."""
    run = request.config.stash.get(slurm_study.KEY, None)
    if run is None:  # not started at collection (e.g. collected by another route): start it now
        run = slurm_study.start()
        request.addfinalizer(run.remove)
    if run.skip:
        pytest.skip(run.skip)
    assert run.up_error is None, run.up_error
    returncode, text = run.wait()
    assert returncode == 0, text[-3000:]
    assert "submitted with SLURM jobid" in text
    assert _same_bits(quick_study, run.work / "results" / "quick") >= 7
