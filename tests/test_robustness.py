"""Bad input, failing realizations, interrupted jobs, unwritable outputs: one-line errors with their exit codes,
nothing half-written (design.md 4)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.cli import main
from pipeline.config import load_config
from pipeline.errors import NumericalFailure
from pipeline.products.reduce import reduce_sigma
from faults import INJECT_ENV, KILL_ENV
from pipeline.run.netcdf import write_netcdf
from pipeline.run.simulate import chunk_dataset

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
HMX = ROOT / "configs" / "verification" / "hmx_air_compaction.yaml"
SMALL = ["monte_carlo.realizations=6", "monte_carlo.chunk_size=3", "grid.cells=40", "time.t_end=10.0e-6",
         "time.output_interval=2.0e-6", "analysis.probe.t=6.0e-6"]


def _cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("sets, key", [
    (["grid.cells=2"], "grid.cells"),
    (["model.limitr=minmod"], "model.limitr"),
    (["time.t_end=-1"], "time.t_end"),
    (["materials.gas.gamma=1.0"], "materials.gas.gamma"),
    (["porosity.bounds=[0.9, 0.5]"], "porosity.bounds"),
    (["porosity.sigma=[-0.1]"], "porosity.sigma"),
    (["nonsense"], "nonsense"),
    (["model.flow=kapila_configuration"], "model.flow"),  # valid in the contract, not implemented: refused
    (["model.compaction.mu_acc=-0.1"], "model.compaction.mu_acc"),
    (["model.compaction.tau=0.0"], "model.compaction.tau"),
])
def test_bad_config_is_one_line_per_error_exit_2_and_no_output(sets, key, tmp_path, capsys):
    out = tmp_path / "never.nc"
    args = ["simulate", HMX, "-o", out]
    for s in sets:
        args += ["-s", s]
    code, _, err = _cli(args, capsys)
    assert code == 2
    assert key in err and "Traceback" not in err
    assert all(line.startswith("config error: ") for line in err.strip().splitlines())
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_file_errors_exit_2(tmp_path, capsys):
    code, _, err = _cli(["check-config", tmp_path / "missing.yaml"], capsys)
    assert code == 2 and "missing.yaml" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: {cells: [\n")
    code, _, err = _cli(["check-config", bad], capsys)
    assert code == 2 and "invalid YAML" in err and len(err.strip().splitlines()) == 1
    code, _, err = _cli(["reduce", QUICK, "--sigma-index", "0", "-o", tmp_path / "p.nc", tmp_path / "nochunk.nc"], capsys)
    assert code == 2 and "nochunk.nc" in err and not (tmp_path / "p.nc").exists()


def test_unwritable_output_exit_2(tmp_path, capsys):
    """/proc refuses new files even to root: a clear one-line error, exit 2, no temporary file left."""
    code, _, err = _cli(["simulate", HMX, "-s", "grid.cells=40", "-o", "/proc/hotspots_test.nc"], capsys)
    assert code == 2 and "/proc/hotspots_test.nc" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) <= 2  # the progress line and the error
    assert not [p for p in os.listdir("/proc") if "hotspots_test" in p]


def test_output_under_a_file_exit_2(tmp_path, capsys):
    """An output folder that cannot be created (a file stands in its way) is bad input, not a crash."""
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    code, _, err = _cli(["simulate", HMX, "-o", blocker / "sub" / "x.nc"], capsys)
    assert code == 2 and "cannot create the output folder" in err


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=200))
def test_cli_random_yaml_gives_valid_config_or_clean_error(text, tmp_path_factory, capsys):
    d = tmp_path_factory.mktemp("fuzz")
    f = d / "c.yaml"
    f.write_text(text, encoding="utf-8")
    code, out, err = _cli(["check-config", f], capsys)
    assert code in (0, 2)
    assert "Traceback" not in err
    if code == 2:
        assert all(line.startswith("config error: ") for line in err.strip().splitlines())
    else:
        assert load_config(f).to_yaml() == out


def test_deterministic_numerical_failure_exit_3_nothing_written(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(INJECT_ENV, "deterministic")
    out = tmp_path / "x.nc"
    code, _, err = _cli(["simulate", HMX, "-s", "grid.cells=40", "-o", out], capsys)
    assert code == 3
    lines = err.strip().splitlines()
    assert lines[-1].startswith("numerical failure:") and "cell 20" in lines[-1]
    assert not out.exists()


def test_failed_realization_is_recorded_excluded_and_counted(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(INJECT_ENV, "0:4")
    cfg = load_config(QUICK, SMALL + ["porosity.sigma=[0.03]", "monte_carlo.max_failed_fraction=0.2"])
    files = []
    for c in range(cfg.n_chunks()):
        ds = chunk_dataset(cfg, 0, c)
        files.append(tmp_path / f"chunk_{c}.nc")
        write_netcdf(ds, files[-1])
    ds = xr.open_mfdataset(files, combine="nested", concat_dim="realization")
    assert list(ds.status.values) == [0, 0, 0, 0, 1, 0]
    assert int(ds.fail_cell.values[4]) == 20 and np.isnan(ds.T_ps.values[4]).all()
    assert np.isfinite(ds.T_ps.values[[0, 1, 2, 3, 5]]).all()
    ds.close()
    p = reduce_sigma(cfg, 0, files)
    assert int(p.n_failed) == 1 and int(p.n_realizations) == 6
    assert list(p.failed_realizations.values) == [4] and int(p.probe_n) == 5
    # above the allowed fraction the reduction raises; the CLI says so in one line, exit 3, and writes nothing
    strict = load_config(QUICK, SMALL + ["porosity.sigma=[0.03]", "monte_carlo.max_failed_fraction=0.1"])
    with pytest.raises(NumericalFailure, match="1 of 6 realizations failed at sigma index 0"):
        reduce_sigma(strict, 0, files)
    prod2 = tmp_path / "prod2.nc"
    sets = sum((["-s", s] for s in SMALL + ["porosity.sigma=[0.03]", "monte_carlo.max_failed_fraction=0.1"]), [])
    code, _, err = _cli(["reduce", QUICK, *sets, "--sigma-index", "0", "-o", prod2, *files], capsys)
    assert code == 3 and err.strip().splitlines()[-1].startswith("numerical failure: 1 of 6 realizations failed")
    assert not prod2.exists()


def test_failure_rule_of_every_estimator(tmp_path, monkeypatch):
    """physics.md 6.7: every estimator leaves a failed run out, counts it, and refuses above
    monte_carlo.max_failed_fraction.  An injected failure in the rare-event reference (rare-mc) is left out
    of its fraction (it was a non-event, which biases low); subset simulation's P is conditioned on success
    (divided by the level-0 fraction that did not fail); the multilevel levels and the sensitivity product
    refuse above the cap through the same helper."""
    from pipeline.errors import NumericalFailure, check_failed_count, check_failed_fraction
    from pipeline.rare import study as rare_study
    from pipeline.rare import subset

    # the helper: the mask of the runs that did not fail, and the refusal above the cap
    np.testing.assert_array_equal(check_failed_fraction([0, 2, 0, 0], 0.25, "runs failed"), [1, 0, 1, 1])
    with pytest.raises(NumericalFailure, match=r"1 of 4 runs failed \(25.0% > .* = 0.2\); status codes \{2: 1\}"):
        check_failed_fraction([0, 2, 0, 0], 0.2, "runs failed")
    # plain-MC reference of the rare-event study, with realization 1 of sigma index 0 made to fail
    monkeypatch.setenv(INJECT_ENV, "0:1")
    cfg = load_config(QUICK, SMALL + ["porosity.sigma=[0.03]"])
    ds = rare_study.plain_mc_dataset(cfg, 0, 0, 4)
    assert list(ds.status.values) == [0, 1, 0, 0] and ds.g_T_ps_max.values[1] == -np.inf
    path = tmp_path / "plain.nc"
    write_netcdf(ds, path)
    g = ds.g_T_ps_max.values[[0, 2, 3]]
    T = [float(np.median(g))]
    k, n, P, _, _ = rare_study.mc_exceedance([path], "T_ps_max", T)[0.03]
    assert n[0] == 3 and k[0] == int((g > T[0]).sum()) and P[0] == k[0] / 3  # not k / 4
    # subset simulation: level 0 of 10 samples, 2 failed (g = -inf), 3 above t: P[E | success] = 3/8
    g0 = np.array([-np.inf, -np.inf, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]).reshape(10, 1)
    lev = subset.Level(-np.inf, g0, None, n_runs=10)
    c = rare_study.estimate_curve(cfg, [lev], [5.5], 0, 2)
    assert c["P"][0] == pytest.approx(3 / 8, rel=1e-12)
    with pytest.raises(NumericalFailure, match="2 of 10 subset"):
        check_failed_count(2, 10, 0.1, "subset-simulation runs failed at sigma index 0, level 0")


def test_killed_chunk_job_leaves_no_file_and_rerun_is_bit_identical(tmp_path):
    """SIGKILL a run-chunk mid-run: nothing under the final name; the rerun equals an uninterrupted run.  The
    job lasts well beyond the kill 0.5 s after "advancing" (loading the kernels alone takes about 1 s, the
    solve of 24 realizations on 200 cells about as long again)."""
    out = tmp_path / "chunk.nc"
    args = [sys.executable, "-m", "pipeline.cli", "run-chunk", str(QUICK), "--sigma-index", "1", "--chunk", "0",
            "-o", str(out), "-s", "monte_carlo.chunk_size=24", "-s", "grid.cells=200"]
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    # wait until the solver is advancing the batch (after compilation and sampling), then kill mid-run
    for line in proc.stderr:
        if "advancing" in line:
            break
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    assert subprocess.run(args, capture_output=True).returncode == 0
    ref = tmp_path / "ref.nc"
    assert subprocess.run(args[:-5] + [str(ref)] + args[-4:], capture_output=True).returncode == 0
    with xr.open_dataset(out) as a, xr.open_dataset(ref) as b:
        for v in a.data_vars:
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)


def _chunk_args(out):
    return [sys.executable, "-m", "pipeline.cli", "run-chunk", str(QUICK), "--sigma-index", "1", "--chunk", "0",
            "-o", str(out)]


@pytest.fixture(scope="module")
def uninterrupted_chunk(tmp_path_factory):
    """The chunk the writer-kill cases rerun, written by a job nobody interrupted."""
    ref = tmp_path_factory.mktemp("ref") / "ref.nc"
    env = {k: v for k, v in os.environ.items() if k != KILL_ENV}
    assert subprocess.run(_chunk_args(ref), capture_output=True, env=env).returncode == 0
    return ref


@pytest.mark.parametrize("point", ["during_write", "before_rename"])
def test_chunk_job_killed_inside_the_writer_leaves_no_file_and_rerun_is_bit_identical(point, tmp_path,
                                                                                     uninterrupted_chunk):
    """SIGKILL inside the writer (fault injection, tests/faults.py KILL_ENV): once half of the variables
    are in the temporary file, and once with the whole file written but not yet renamed.  Nothing may exist
    under the final name (a writer that wrote to it directly, or renamed before it finished, fails here);
    the temporary file shows the kill happened inside the write; the rerun equals an uninterrupted run bit
    for bit."""
    out = tmp_path / "chunk.nc"
    args = _chunk_args(out)
    killed = subprocess.run(args, capture_output=True, text=True, env=dict(os.environ, **{KILL_ENV: point}))
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    assert not out.exists()
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".chunk.nc.") and left[0].endswith(".tmp"), left
    with xr.open_dataset(tmp_path / left[0]) as partial:  # what the writer had written when it died
        n_partial = len(partial.data_vars)
    env = {k: v for k, v in os.environ.items() if k != KILL_ENV}
    assert subprocess.run(args, capture_output=True, env=env).returncode == 0
    with xr.open_dataset(out) as a, xr.open_dataset(uninterrupted_chunk) as b:
        assert set(a.data_vars) == set(b.data_vars)
        assert (n_partial < len(a.data_vars)) == (point == "during_write")
        for v in a.data_vars:
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)
