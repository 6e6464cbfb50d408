"""Cost before work: estimates against measured chunk jobs and against the step counts, frames and arrays of
real short runs, the scaling of the CPU-time model, refusal of a job that cannot fit, and the CPU-time figures
taken from this machine's stored bench (pipeline/perf/machine.py) or the documented defaults."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline.perf import cost

from pipeline.perf import machine
from pipeline.config import load_config, yaml_load
from pipeline.perf.cost import estimate, estimate_study
from pipeline.run.parameters import output_times
from pipeline.run.simulate import chunk_variables, run_batch
from solver import numba_setup

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
PAPER = ROOT / "configs" / "paper.yaml"
HOTSPOTS = [sys.executable, "-m", "pipeline.cli"]
# Peak RSS of a child process, measured by the parent's rusage (Linux: kilobytes).
MEASURE = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
           "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024); sys.exit(r.returncode)")


@pytest.fixture(autouse=True)
def _no_stored_bench(monkeypatch, tmp_path):
    """Every test here starts on a machine without a stored bench (an empty cache folder) and without
    HOTSPOTS_GRIND_NS; the Numba cache stays where it is (numba_setup keys it on XDG_CACHE_HOME too)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", numba_setup.CACHE_DIR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("HOTSPOTS_GRIND_NS", raising=False)


def _cli(*args, **kw):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    return subprocess.run(HOTSPOTS + list(args), capture_output=True, text=True, env=env, timeout=900, **kw)


def _measured_chunk(cfg_path, sets, sigma_index, out):
    args = ["run-chunk", str(cfg_path), *sum((["-s", s] for s in sets), []), "--sigma-index", str(sigma_index),
            "--chunk", "0", "-o", str(out)]
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", MEASURE, *HOTSPOTS, *args], capture_output=True, text=True,
                       env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return float(r.stdout.split()[-1]), out.stat().st_size


# the quick study, and a paper chunk whose saved frames dominate its memory: 1361 dense frames of 200 cells
# (the frame memory of 681 frames on 400 cells, at a quarter of the solve)
CASES = {
    "quick": (QUICK, [], 1),
    "dense frames": (PAPER, ["monte_carlo.realizations=40", "monte_carlo.chunk_size=40",
                             "time.output_interval=0.025e-6"], 4),
}


@pytest.mark.parametrize("name", list(CASES))
def test_estimates_within_30_percent_of_a_measured_chunk_job(name, tmp_path):
    path, sets, s = CASES[name]
    est = estimate(load_config(path, sets))
    rss, size = _measured_chunk(path, sets, s, tmp_path / "chunk.nc")
    assert abs(est.chunk_peak_bytes / rss - 1) < 0.3, (name, est.chunk_peak_bytes, rss)
    assert abs(est.chunk_file_bytes / size - 1) < 0.3, (name, est.chunk_file_bytes, size)
    with xr.open_dataset(tmp_path / "chunk.nc") as ds:  # the CFL step count the CPU time is built on
        assert abs(est.steps / float(ds.steps.mean()) - 1) < 0.1, (name, est.steps, float(ds.steps.mean()))


# a short study: 50 cells of 0.32 mm, 10 us (about 200 CFL steps); every run below takes milliseconds
SHORT = ["grid.cells=50", "time.t_end=10e-6", "analysis.probe.t=5e-6", "time.output_interval=1e-6",
         "porosity.sigma=[0.01]", "monte_carlo.realizations=8", "monte_carlo.chunk_size=8"]


def _mean_beds(cfg):
    """A full chunk of the mean bed: alpha_s (cells, chunk_size)."""
    return np.full((cfg.grid.cells, cfg.monte_carlo.chunk_size), cfg.porosity.mean)


@pytest.mark.parametrize("sets", [SHORT, SHORT + ["grid.cells=100", "grid.length=0.032"], ["grid.cells=100"],
                                  SHORT + ["model.flow=finite_rate"]],
                         ids=["short", "short, twice the bed", "quick", "short, F2"])
def test_steps_per_realization_counts_the_cfl_steps_of_a_real_run(sets):
    """The estimate takes the fastest wave of the initial state, |u_piston| + c_s(p0); behind the shock the
    solid is compressed and faster, so a real run takes at least as many CFL steps, and at most 10 % more (the
    bound the chunk-job check above states).  A wrong dx, CFL number or sound speed (c_s from p_inf, the
    density or gamma wrongly) breaks one side."""
    cfg = load_config(QUICK, sets)
    out = run_batch(cfg, None)
    assert out["status"][0] == 0
    steps = int(out["steps"][0])
    est = cost.steps_per_realization(cfg)
    assert estimate(cfg).steps == est
    assert est <= steps <= 1.1 * est, (sets, est, steps)


FRAME_CASES = [
    pytest.param(["time.output_interval=1e-6"], id="every 1 us, four fields"),
    pytest.param(["time.output_interval=0.5e-6", "output.fields=[T_ps]"], id="every 0.5 us, T_ps only"),
    pytest.param(["time.output_interval=2.5e-6"], id="every 2.5 us"),
    # output_times ends with t_end itself, after a shorter last interval: 0, 3, 6, 9, 10 us
    pytest.param(["time.output_interval=3e-6"], id="every 3 us (t_end not a multiple)"),
]


@pytest.mark.parametrize("sets", FRAME_CASES)
def test_frame_memory_is_that_of_the_frames_a_run_records(sets):
    """The frame term of the peak memory is FRAME_COPIES x the frames array a chunk's run allocates (fields
    x output times x cells x realizations, float64): the estimate less FRAME_COPIES x that array's size is
    the same for every choice of saved fields and output interval.  Counting the frames otherwise than the
    run's output times (pipeline/run/parameters.py output_times), or the fields otherwise than the solver
    records them (the energy audit's fields included), breaks it."""

    def rest(extra):
        cfg = load_config(QUICK, SHORT + extra)
        frames = run_batch(cfg, _mean_beds(cfg))["frames"]
        assert frames.shape[1] == len(output_times(cfg))
        return estimate(cfg).chunk_peak_bytes - cost.FRAME_COPIES * frames.nbytes

    assert rest(sets) == pytest.approx(rest([]), rel=1e-12)


def test_accumulator_memory_holds_at_least_the_accumulators_a_run_returns():
    """Three more thresholds add at least the (threshold, cell, realization) accumulators a run returns
    (ACC_COPIES x more: the solver keeps a running interval per threshold too, and copies per block)."""
    def acc(thresholds):
        cfg = load_config(QUICK, SHORT + [f"analysis.T_ig={thresholds}"])
        out = run_batch(cfg, _mean_beds(cfg))
        return estimate(cfg).chunk_peak_bytes, out["time_above"].nbytes + out["longest_above"].nbytes

    (peak1, arrays1), (peak4, arrays4) = acc("[650.0]"), acc("[600.0, 650.0, 700.0, 750.0]")
    assert arrays4 == 4 * arrays1
    assert peak4 - peak1 >= cost.ACC_COPIES * (arrays4 - arrays1)


def test_cpu_model_scales_with_the_work(monkeypatch):
    """Properties of the CPU-time model under a stored bench, not its formula: with no fixed and no output
    cost the CPU time is the solve alone; the solve is proportional to the grind figure, to the cells at a
    fixed cell size (the same steps), to the realizations whatever the chunking and to the number of sigma;
    the fixed part is the figure times the number of chunk jobs (ceil(R / chunk) per sigma, the last chunk
    shorter); the output part is the figure times the (realization, x, t) values a chunk job writes,
    counted in a real chunk's variables."""
    def cpu(figures, sets):
        machine.save({"grind_ns": {"kapila": figures[0]}, "job_fixed_cpu_s": figures[1],
                      "output_ns_per_value": figures[2]})
        e = estimate(load_config(QUICK, SHORT + sets))
        return e.cpu_seconds, e.solve_cpu_seconds, e.steps

    total, solve, steps = cpu((100.0, 0.0, 0.0), [])
    assert total == pytest.approx(solve, rel=1e-12) and solve > 0
    assert cpu((200.0, 0.0, 0.0), [])[1] == pytest.approx(2 * solve, rel=1e-12)
    wide = cpu((100.0, 0.0, 0.0), ["grid.cells=100", "grid.length=0.032"])
    assert wide[2] == steps and wide[1] == pytest.approx(2 * solve, rel=1e-12)
    assert cpu((100.0, 0.0, 0.0), ["monte_carlo.realizations=24"])[1] == pytest.approx(3 * solve, rel=1e-12)
    assert cpu((100.0, 0.0, 0.0), ["porosity.sigma=[0.01, 0.05]"])[1] == pytest.approx(2 * solve, rel=1e-12)

    # 25 realizations in chunks of 10: 3 jobs per sigma, two sigma; against one job of 25 per sigma
    ragged = ["monte_carlo.realizations=25", "monte_carlo.chunk_size=10", "porosity.sigma=[0.01, 0.05]"]
    whole = ["monte_carlo.realizations=25", "monte_carlo.chunk_size=25", "porosity.sigma=[0.01, 0.05]"]
    for figures in ((100.0, 7.5, 0.0), (100.0, 7.5, 40.0)):
        (t_r, s_r, _), (t_w, s_w, _) = cpu(figures, ragged), cpu(figures, whole)
        assert s_r == pytest.approx(s_w, rel=1e-12)
        assert t_r - s_r == pytest.approx(t_w - s_w + 2 * 2 * 7.5, rel=1e-12)  # 6 jobs against 2
    t_r, s_r, _ = cpu((100.0, 7.5, 0.0), ragged)
    assert t_r - s_r == pytest.approx(6 * 7.5, rel=1e-12)

    cfg = load_config(QUICK, SHORT)
    data, _, _ = chunk_variables(cfg, 0, 0)
    written = sum(np.size(v[1]) for v in data.values() if set(v[0]) == {"realization", "x", "t"})
    total, solve, _ = cpu((100.0, 0.0, 40.0), [])
    assert total - solve == pytest.approx(40.0e-9 * written, rel=1e-12)


def test_job_bigger_than_memory_is_refused_before_anything_is_allocated(tmp_path):
    out = tmp_path / "chunk.nc"
    r = _cli("run-chunk", str(PAPER), "-s", "grid.cells=3000000", "--sigma-index", "0", "--chunk", "0", "-o", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "available" in lines[0] and "chunk job needs" in lines[0], r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []
    r = _cli("check-config", str(PAPER), "-s", "grid.cells=3000000")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and r.stdout == ""


def test_check_config_prints_the_cost_and_still_the_resolved_yaml():
    r = _cli("check-config", str(QUICK))
    assert r.returncode == 0, r.stderr
    assert load_config(QUICK).to_dict() == yaml_load(r.stdout)
    cost = [line for line in r.stderr.splitlines() if "cost:" in line]
    assert len(cost) == 1
    for part in ("4 chunk jobs", "peak memory per chunk job", "output", "CPU time", "grind time"):
        assert part in cost[0], cost[0]


def test_sweep_cost_adds_up_the_points():
    one = estimate_study(load_config(QUICK))
    three = estimate_study(load_config(QUICK, ["sweep.boundary.left.velocity=[40, 60, 80]"]))
    assert three.points == 3 and three.chunk_jobs == 3 * one.chunk_jobs
    assert three.jobs == 3 * one.jobs + 2
    assert three.chunk_peak_bytes == one.chunk_peak_bytes


def test_default_grind_time_follows_the_flow_model(monkeypatch):
    """F2 costs more per cell-step than F0; without a bench the same study under F2 is estimated dearer by
    the ratio docs/performance.md states for the cost model (58 ns per cell-step for F0, 58 x 239.9/151.6
    = 91.8 ns for F2), and check-config names the flow whose default it used."""
    converged = ROOT / "configs" / "converged.yaml"
    f2 = load_config(converged)
    f0 = load_config(converged, ["model.flow=kapila"])
    assert f2.model.flow == "finite_rate"
    e2, e0 = estimate(f2), estimate(f0)
    assert e2.steps == e0.steps  # the same CFL steps: only the grind time differs
    assert e2.cpu_seconds > 1.4 * e0.cpu_seconds
    assert e0.solve_cpu_seconds / e2.solve_cpu_seconds == pytest.approx(58.0 / 91.8, rel=1e-3)
    s2, s0 = estimate_study(f2), estimate_study(f0)
    assert s2.cpu_seconds > s0.cpu_seconds and s2.grind_ns > s0.grind_ns and "finite_rate" in s2.grind_source
    monkeypatch.setenv("HOTSPOTS_GRIND_NS", "100")  # a measured grind time overrides either default
    assert estimate(f2).cpu_seconds == estimate(f0).cpu_seconds


def test_the_pore_shell_model_costs_its_measured_ratio_more():
    """hotspot.model: shell costs 2.4 times the closure per cell-step on the paper problem (docs/performance.md,
    the pore-shell model in the time loop): the same study's solve is estimated that much dearer, with the same
    steps (the shell does not feed back into the flow), and check-config says so."""
    paper = ROOT / "configs" / "paper.yaml"
    closure, shell = load_config(paper), load_config(paper, ["hotspot.model=shell"])
    ec, es = estimate(closure), estimate(shell)
    assert es.steps == ec.steps
    assert es.solve_cpu_seconds / ec.solve_cpu_seconds == pytest.approx(2.4, rel=1e-12)
    study = estimate_study(shell)
    assert study.grind_ns == pytest.approx(2.4 * estimate_study(closure).grind_ns) and "pore-shell" in study.grind_source


def _closed_form_cpu(cfg, grind_ns, fixed_s, output_ns):
    """CPU seconds of every chunk job of ``cfg``, the model of pipeline/perf/cost.py written out: per job
    fixed + grind x cells x steps + output x saved values, chunk by chunk (the last chunk shorter), summed
    over sigma.  The frames are the run's output times; the steps are checked against real runs above."""
    nx, nt = cfg.grid.cells, len(output_times(cfg))
    nf = len(set(cfg.output.fields) | {"inflow_fraction"})
    steps = estimate(cfg).steps
    sizes = [len(cfg.chunk_realizations(c)) for c in range(cfg.n_chunks())]
    return len(cfg.porosity.sigma) * sum(fixed_s + 1e-9 * r * nx * (grind_ns * steps + output_ns * nf * nt)
                                         for r in sizes)


def test_cpu_time_comes_from_this_machines_stored_bench(monkeypatch):
    """Without a stored bench the estimate is the closed form with the documented defaults and says so
    (naming `hotspots bench --save`); a bench stored for this machine (machine.save, as `bench --save`
    writes it) replaces all three figures, per flow; a file of another machine, or an unreadable one, is not
    used (the default, with a note); HOTSPOTS_GRIND_NS still overrides the grind time alone.  A last chunk
    costed as a full one (25 realizations in chunks of 10), a figure read from another machine's file, or a
    job cost without its fixed part fails."""
    cfg = load_config(QUICK, ["monte_carlo.realizations=25", "monte_carlo.chunk_size=10"])
    default = cost.machine_figures("kapila")
    assert "documented default" in default.source and "hotspots bench --save" in default.source
    assert (default.grind_ns, default.job_fixed_cpu_s, default.output_ns_per_value) == (
        cost.DEFAULT_GRIND_NS["kapila"], cost.DEFAULT_JOB_FIXED_CPU_S, cost.DEFAULT_OUTPUT_NS_PER_VALUE)
    assert estimate(cfg).cpu_seconds == pytest.approx(_closed_form_cpu(
        cfg, cost.DEFAULT_GRIND_NS["kapila"], cost.DEFAULT_JOB_FIXED_CPU_S, cost.DEFAULT_OUTPUT_NS_PER_VALUE))

    # another machine's figures, and garbage under this machine's name: the defaults, with a note
    other = machine.calibration_file("0" * 16)
    other.parent.mkdir(parents=True)
    other.write_text(json.dumps({"grind_ns": {"kapila": 1.0}, "job_fixed_cpu_s": 0.0, "output_ns_per_value": 0.0}))
    assert cost.machine_figures("kapila").grind_ns == cost.DEFAULT_GRIND_NS["kapila"]
    machine.calibration_file().write_text("{not json")
    broken = cost.machine_figures("kapila")
    assert broken.grind_ns == cost.DEFAULT_GRIND_NS["kapila"] and "unreadable" in broken.source

    path = machine.save({"grind_ns": {"kapila": 250.0, "finite_rate": 700.0}, "job_fixed_cpu_s": 7.5,
                         "output_ns_per_value": 40.0})
    assert path == machine.calibration_file() and path.parent == other.parent
    fig = cost.machine_figures("kapila")
    assert (fig.grind_ns, fig.job_fixed_cpu_s, fig.output_ns_per_value) == (250.0, 7.5, 40.0)
    assert str(path) in fig.source
    assert estimate(cfg).cpu_seconds == pytest.approx(_closed_form_cpu(cfg, 250.0, 7.5, 40.0))
    f2 = load_config(QUICK, ["model.flow=finite_rate"])
    assert estimate(f2).cpu_seconds == pytest.approx(_closed_form_cpu(f2, 700.0, 7.5, 40.0))
    study = estimate_study(cfg)
    assert study.grind_ns == 250.0 and str(path) in study.lines()[0]
    monkeypatch.setenv("HOTSPOTS_GRIND_NS", "90")
    assert estimate(cfg).cpu_seconds == pytest.approx(_closed_form_cpu(cfg, 90.0, 7.5, 40.0))
    assert "HOTSPOTS_GRIND_NS" in cost.machine_figures("kapila").source


def test_check_config_and_the_workflow_resources_use_the_stored_bench(tmp_path):
    """`hotspots check-config` (a new process) prints the CPU time from the stored figures and names their
    file; the workflow's chunk runtime limit (Plan.chunk_runtime_min, 3x the estimate + 5 min) follows them:
    a machine stored 100x slower than the default gets a limit from its own figures."""
    from pipeline.workflow import Plan

    cfg = load_config(QUICK)
    before = Plan(cfg).chunk_runtime_min(f"results/{cfg.study}")
    slow = {"grind_ns": {"kapila": 100 * cost.DEFAULT_GRIND_NS["kapila"]}, "job_fixed_cpu_s": 30.0,
            "output_ns_per_value": 100 * cost.DEFAULT_OUTPUT_NS_PER_VALUE}
    path = machine.save(slow)
    job = _closed_form_cpu(load_config(QUICK, [f"monte_carlo.realizations={cfg.monte_carlo.chunk_size}",
                                               "porosity.sigma=[0.01]"]), 100 * cost.DEFAULT_GRIND_NS["kapila"],
                           30.0, 100 * cost.DEFAULT_OUTPUT_NS_PER_VALUE)
    after = Plan(cfg).chunk_runtime_min(f"results/{cfg.study}")
    assert after == max(5, int(3 * job / 60) + 5) and after > before
    r = _cli("check-config", str(QUICK))
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stderr.splitlines() if "cost:" in x)
    assert str(path) in line and f"grind time {100 * cost.DEFAULT_GRIND_NS['kapila']:g} ns" in line
    seconds = _closed_form_cpu(cfg, 100 * cost.DEFAULT_GRIND_NS["kapila"], 30.0, 100 * cost.DEFAULT_OUTPUT_NS_PER_VALUE)
    value, unit = line.split("CPU time ~")[1].split()[:2]
    assert math.isclose(float(value) * {"s": 1, "min": 60, "h": 3600}[unit], seconds, rel_tol=5e-3), line
