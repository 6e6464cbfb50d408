"""Grind-time benchmark (`hotspots bench`) and kernel warm-up (`hotspots warmup`).

The benchmark runs the paper problem (physics.md 11: PHYS HMX-air, piston 60 m/s into a 1.6 cm bed,
white-noise alpha_s, configuration energy A = 3e4 J/kg) for a fixed number of time steps and reports

* ``ns_per_cell_step``: wall time / (cells * steps * realizations), in ns, i.e. the cost of one cell of one
  realization advanced by one full time step;
* ``ns_per_cell_eq_rhs``: wall time / (cells * NVAR * rhs evaluations * realizations), with
  rhs evaluations = steps * order (one per Runge-Kutta stage), a scheme-independent grind time;

for four model variants (first order without the hot-spot model, second order without it, the full
second-order model with the hot-spot model and four residence-time thresholds, and the same under the
finite-rate compaction F2 at the default rate) and each thread count, over
``steps`` time steps from the initial state, every cell stepped (``model.rest_tolerance`` 0: the kernels' cost
per cell-step); and ``whole_run``: the full model over the paper study's whole
problem (34 us, its output times and fields), the solve of a real chunk job; and ``chunk_job``: one
``hotspots run-chunk --timing`` of the paper study in a process of its own (``chunk_realizations``
realizations, one thread), its wall and CPU time phase by phase (pipeline/run/timing.py) and the three figures
that predict a chunk job's CPU time (pipeline/perf/cost.py): ``fixed_cpu_s`` per job, ``solve_ns_per_cell_step``
and ``output_ns_per_value``; ``ns_per_cell_step`` there is the whole job's CPU time per cell-step, what a
study pays.  ``save=True`` (``hotspots bench --save``) stores these figures for this machine
(pipeline/perf/machine.py), where ``hotspots check-config`` and the workflow's resources find them.
Every kernel is compiled (or loaded from the Numba cache) before timing; the best of five repeats is kept (a
shared virtual machine varies by 5-10 % from run to run; the best of several is the machine's own speed).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from solver import flags
from solver import state
from solver.integrate import integrate
from solver.params import Params

from . import machine
from ..config import DEFAULTS_FILE

#: the paper study: the config module's default file (the packaged copy in an installed package,
#: configs/paper.yaml in a checkout)
PAPER_CONFIG = Path(DEFAULTS_FILE)
BENCH_SIGMA = 0.03  # the middle of the paper's sweep
# the benchmark fixes the step count through t_end = steps * cfl dx / C_EST (the bed's frozen sound speed
# is about 3000 m/s; the actual step count is measured and used)
C_EST = 3000.0
# name: (order, hotspot, flow); "full_finite_rate" is the full model under F2 at the default rate
VARIANTS = {"first_order": (1, 0, state.FLOW_INSTANT), "second_order": (2, 0, state.FLOW_INSTANT),
            "full": (2, 1, state.FLOW_INSTANT), "full_finite_rate": (2, 1, state.FLOW_FINITE_RATE)}
FIELDS = (state.F_ALPHA_S, state.F_P, state.F_T_PS, state.F_RATE)


def paper_config(cells: int, order: int = 2, realizations: int = 1, seed: int = 1, extra=()):
    """The paper study (configs/paper.yaml) on ``cells`` cells at sigma = BENCH_SIGMA: the benchmark problem
    (``extra``: further ``key=value`` overrides)."""
    from ..config import load_config

    return load_config(PAPER_CONFIG, [f"grid.cells={cells}", f"model.order={order}",
                                      f"model.cfl={0.5 if order == 2 else 0.8}", f"porosity.sigma=[{BENCH_SIGMA}]",
                                      f"monte_carlo.realizations={realizations}", f"monte_carlo.seed={seed}",
                                      *extra])


def paper_params(cells: int, order: int = 2, hotspot: int = 1, flow: int = state.FLOW_INSTANT) -> Params:
    """Solver parameters of the paper problem (MUSCL + SSP-RK2 at CFL 0.5, or Euler at 0.8); hotspot 0/1;
    flow F0 or F2 (at the default model.compaction.mu_acc)."""
    from ..config import DEFAULT_MU_ACC
    from ..run.parameters import solver_params

    return solver_params(paper_config(cells, order))._replace(hotspot=hotspot, flow=flow, mu_acc=DEFAULT_MU_ACC)


def paper_state(prm: Params, cells: int, realizations: int, seed: int = 1) -> np.ndarray:
    """Initial conserved state of ``realizations`` random beds of the paper study (white noise, resampled)."""
    from ..run.parameters import initial_state
    from ..run.simulate import sample_fields

    cfg = paper_config(cells, prm.order, realizations, seed)
    alpha, _ = sample_fields(cfg, 0, range(realizations))
    return initial_state(cfg, prm, alpha)


def paper_thresholds() -> np.ndarray:
    """T_ig of the paper study (K): the residence-time accumulators the full model updates."""
    return np.asarray(paper_config(16).analysis.T_ig, float)


def _time_variant(prm, U0, times, T_ig, threads, repeats):
    """Best wall time of ``repeats`` runs and the total number of (realization) steps taken."""
    best = math.inf
    steps = 0
    for _ in range(repeats):
        U = U0.copy()
        t0 = time.perf_counter()
        out = integrate(U, times, prm, FIELDS, T_ig, threads=threads)
        wall = time.perf_counter() - t0
        if np.any(out["status"] != 0):
            raise RuntimeError(f"benchmark run failed: status {out['status']}")
        best = min(best, wall)
        steps = int(out["steps"].sum())
    return best, steps


def _time_whole_run(cells, realizations, threads, repeats, flow=state.FLOW_INSTANT, shell=False):
    """The full model over the paper study's whole problem: its t_end, output times, fields and T_ig; with
    ``shell`` the pore-shell model in place of the closure (hotspot.model: shell, docs/hotspot_shell.md 8).

    The fixed-step variants time the first ~200 steps, where the bed ahead of the wave is at rest and the
    hot-spot closure runs in few cells; over a whole run the closure runs in every compacted cell behind
    the front and each realization lands its steps on every output time.  This is what a chunk job costs.
    """
    from ..run.parameters import FIELD_CODE, output_times

    cfg = paper_config(cells, 2, realizations)
    prm = paper_params(cells, 2, 1, flow)
    if shell:
        from ..run.parameters import solver_params

        shelled = solver_params(paper_config(cells, 2, realizations, extra=("hotspot.model=shell",)))
        prm = prm._replace(shell=shelled.shell, shell_nodes=shelled.shell_nodes, shell_stretch=shelled.shell_stretch,
                           heat=shelled.heat)
    U0 = paper_state(prm, cells, realizations)
    times = output_times(cfg)
    fields = [FIELD_CODE[f] for f in cfg.output.fields]
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    out = {"t_end": float(times[-1]), "frames": int(times.size), "fields": list(cfg.output.fields),
           "ns_per_cell_step": {}, "wall_s": {}}
    for n in threads:
        best = math.inf
        for _ in range(repeats):
            U = U0.copy()
            t0 = time.perf_counter()
            res = integrate(U, times, prm, fields, T_ig, threads=n)
            best = min(best, time.perf_counter() - t0)
            if np.any(res["status"] != 0):
                raise RuntimeError(f"benchmark run failed: status {res['status']}")
        total_steps = int(res["steps"].sum())
        out["ns_per_cell_step"][str(n)] = 1e9 * best / (cells * total_steps)
        out["wall_s"][str(n)] = best
        out["steps"] = total_steps / realizations
        # the share of the cell-steps the solver updated (the rest: the bed at rest ahead of the wave)
        out["updated_fraction"] = float(res["cell_updates"].sum()) / (cells * total_steps)
    return out


def time_chunk_job(cells: int, realizations: int) -> dict:
    """One ``hotspots run-chunk --timing`` of the paper study (``cells`` cells, one chunk of ``realizations``
    at sigma = BENCH_SIGMA, one thread) in a new process: its timing report (pipeline/run/timing.py)."""
    sets = [f"grid.cells={cells}", f"porosity.sigma=[{BENCH_SIGMA}]", f"monte_carlo.realizations={realizations}",
            f"monte_carlo.chunk_size={realizations}"]
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="hotspots-bench-") as tmp:
        cmd = [sys.executable, "-m", "pipeline.cli", "run-chunk", str(PAPER_CONFIG), *sum((["-s", s] for s in sets), []),
               "--sigma-index", "0", "--chunk", "0", "-o", os.path.join(tmp, "chunk.nc"), "--timing"]
        run = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if run.returncode != 0:
        raise RuntimeError(f"benchmark chunk job failed (exit {run.returncode}): {run.stderr.strip()[-500:]}")
    return json.loads(run.stdout)


# ----------------------------------------------------------------------------------------------------
# One chunk job phase by phase (``hotspots run-chunk --timing``; the recorder is pipeline/run/timing.py)
# ----------------------------------------------------------------------------------------------------

#: the phases a chunk job pays whatever its size (per job, not per realization)
FIXED_PHASES = ("start-up", "config (import, load, validate)", "imports", "checks", "Numba cache loading")
#: the phases that grow with the saved frames (fields x frames x cells x realizations)
OUTPUT_PHASES = ("labelling", "NetCDF write (encode, compress, HDF5, rename)")
SOLVE_PHASE = "solve (integrate: steps, frames, accumulators)"


def load_kernels(cfg, threads: int) -> None:
    """Load the run's kernels from the Numba cache (or compile them) on a tiny problem of the config's own
    types (:func:`warm_up`), so that the solve phase of ``run-chunk --timing`` is the solve alone."""
    from ..run.timing import phase

    with phase("Numba cache loading"):
        warm_up(cfg, threads=threads)


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    value = fn()
    return value, time.perf_counter() - w0, time.process_time() - c0


def _fsync(path) -> None:
    """The file's data and its folder entry (the rename) on disk."""
    for p in (path, os.path.dirname(os.path.abspath(path))):
        fd = os.open(p, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def report_chunk_job(cfg, args, chunk, log) -> dict:
    """Finish the timing of a chunk job (``chunk``: the (data, coords, attrs) written to ``args.output``):
    its fsync, two measurements by difference that are not part of the job (frame recording: the same beds
    solved again with no output time between 0 and t_end, the steps being independent of the output times;
    zlib + shuffle: the same variables written again uncompressed), and the per-unit figures of the cost
    model; the table through ``log``, one JSON object on stdout; returns it."""
    import resource

    from ..run import timing
    from ..config import load_config
    from ..run.netcdf import saved_fields, write_variables
    from ..run.simulate import run_batch

    data, coords, attrs = chunk
    rec = timing.active()
    with timing.phase("fsync (file and folder; --timing only)"):
        _fsync(args.output)
    with timing.suspended():
        bare = load_config(args.config, list(args.overrides) + [f"time.output_interval={float(cfg.time.t_end)!r}"])
        alpha0 = np.ascontiguousarray(data["alpha_s_initial"][1].T)
        out, wall, cpu = _timed(lambda: run_batch(bare, alpha0, args.threads))
        solve = rec.as_dict()["phases"][SOLVE_PHASE]
        rec.extra["frame recording (solve minus a solve without frames)"] = {
            "wall_s": solve["wall_s"] - wall, "cpu_s": solve["cpu_s"] - cpu,
            "same_steps": bool(np.array_equal(out["steps"], data["steps"][1]))}
        with tempfile.TemporaryDirectory(prefix=".timing-", dir=os.path.dirname(os.path.abspath(args.output))) as tmp:
            plain = os.path.join(tmp, "uncompressed.nc")
            _, wall, cpu = _timed(lambda: write_variables(plain, data, coords, attrs, cfg.output.dtype, compress=False))
            size = os.path.getsize(plain)
        write = rec.as_dict()["phases"][OUTPUT_PHASES[1]]
        rec.extra["zlib + shuffle (write minus an uncompressed write)"] = {
            "wall_s": write["wall_s"] - wall, "cpu_s": write["cpu_s"] - cpu,
            "bytes": os.path.getsize(args.output), "uncompressed_bytes": size}
    result = rec.as_dict()
    cells, R = cfg.grid.cells, len(coords["realization"][1])
    steps = int(np.sum(data["steps"][1]))
    values = len(saved_fields(cfg)) * len(coords["t"][1]) * cells * R
    ph = result["phases"]

    def cpu_of(names):
        return sum(ph[n]["cpu_s"] for n in names if n in ph)

    result.update({
        "cells": cells, "realizations": R, "steps": steps / R, "saved_values": values,
        "ns_per_cell_step": {"wall": 1e9 * result["wall_s"] / (cells * steps),
                             "cpu": 1e9 * result["cpu_s"] / (cells * steps)},
        # the three terms of the cost model (pipeline/perf/cost.py): per job, per cell-step, per saved value
        "fixed_cpu_s": cpu_of(FIXED_PHASES),
        "solve_ns_per_cell_step": 1e9 * ph[SOLVE_PHASE]["cpu_s"] / (cells * steps),
        "output_ns_per_value": 1e9 * cpu_of(OUTPUT_PHASES) / values,
        "max_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    })
    for line in rec.lines():
        log(line)
    print(json.dumps(result), flush=True)
    return result


def machine_figures(result: dict) -> dict:
    """The figures of the cost model (pipeline/perf/machine.py FIGURES) from a bench result with a chunk job: its
    solve's CPU grind time for F0, F2's scaled by the whole-run (else the fixed-step) F2/F0 ratio of the
    same bench, its fixed CPU time per job and its CPU time per saved value."""
    job = result.get("chunk_job")
    if job is None:
        raise ValueError("--save: the stored figures come from the chunk job (drop --no-chunk-job)")
    if "whole_run" in result:
        f0, f2 = result["whole_run"]["ns_per_cell_step"], result["whole_run_finite_rate"]["ns_per_cell_step"]
    else:
        f0, f2 = result["ns_per_cell_step"]["full"], result["ns_per_cell_step"]["full_finite_rate"]
    n = min(f0, key=int)  # the fewest threads measured: the chunk jobs run on one
    g0 = job["solve_ns_per_cell_step"]
    return {"grind_ns": {"kapila": g0, "kapila_configuration": g0, "finite_rate": g0 * f2[n] / f0[n]},
            "job_fixed_cpu_s": job["fixed_cpu_s"], "output_ns_per_value": job["output_ns_per_value"]}


def run_bench(cells=200, realizations=64, steps=200, threads=(1, 2), repeats=5, file=None, whole_run=True,
              chunk_realizations=None, save=False):
    """Time the three model variants on the paper problem; print one JSON object and return it as a dict.

    ``steps`` in the output is the mean number of steps per realization (each takes its own CFL step).
    ``whole_run`` adds the full model over the whole paper problem (``_time_whole_run``, best of 3).
    ``chunk_realizations`` (default: the paper study's chunk size; 0: none) adds the chunk job
    (:func:`time_chunk_job`); ``save`` stores :func:`machine_figures` for this machine (``saved_to``).
    """
    if chunk_realizations is None:
        chunk_realizations = paper_config(cells).monte_carlo.chunk_size
    if save and not chunk_realizations:
        raise ValueError("--save: the stored figures come from the chunk job (drop --no-chunk-job)")
    threads = [int(t) for t in threads]
    file = sys.stdout if file is None else file
    result = {"cells": int(cells), "realizations": int(realizations), "steps": None,
              "ns_per_cell_step": {}, "ns_per_cell_eq_rhs": {}, "compile_s": None}
    compile_s = 0.0
    steps_taken = {}
    T_ig = paper_thresholds()
    for name, (order, hotspot, flow) in VARIANTS.items():
        # every cell stepped: the fixed-step variants measure the kernels' cost per cell-step (the whole runs
        # leave the bed at rest ahead of the wave unstepped, as a study does: physics.md 4.7)
        prm = paper_params(cells, order, hotspot, flow)._replace(rest_tol=0.0)
        U0 = paper_state(prm, cells, realizations)
        t_end = steps * prm.cfl * prm.dx / C_EST
        times = np.array([0.0, t_end])
        # warm: compile (or load from the cache) the serial and the parallel entry points
        t0 = time.perf_counter()
        for n in sorted(set(threads)):
            # block=1 so that two realizations already take the threaded entry point when n > 1
            integrate(U0[:, :, : min(2, realizations)].copy(), np.array([0.0, 3 * t_end / steps]), prm, FIELDS,
                      T_ig, threads=n, block=1)
        compile_s += time.perf_counter() - t0
        per_step, per_rhs = {}, {}
        for n in threads:
            wall, total_steps = _time_variant(prm, U0, times, T_ig, n, repeats)
            per_step[str(n)] = 1e9 * wall / (cells * total_steps)
            per_rhs[str(n)] = 1e9 * wall / (cells * state.NVAR * total_steps * order)
        steps_taken[name] = total_steps / realizations
        result["ns_per_cell_step"][name] = per_step
        result["ns_per_cell_eq_rhs"][name] = per_rhs
    # F2 takes its own steps (its frozen sound speed differs behind the front): reported apart
    result["steps_finite_rate"] = steps_taken.pop("full_finite_rate")
    result["steps"] = steps_taken["full"] if len(set(steps_taken.values())) == 1 else steps_taken
    if whole_run:
        result["whole_run"] = _time_whole_run(cells, realizations, threads, repeats=3)
        result["whole_run_finite_rate"] = _time_whole_run(cells, realizations, threads, repeats=3,
                                                          flow=state.FLOW_FINITE_RATE)
        result["whole_run_shell"] = _time_whole_run(cells, realizations, threads, repeats=3, shell=True)
    result["compile_s"] = compile_s
    if chunk_realizations:
        result["chunk_job"] = time_chunk_job(cells, chunk_realizations)
    result["cpu"] = machine.cpu_model()
    result["cores"] = machine.cores()
    result["machine"] = machine.machine_key()
    result["numba"] = numba.__version__
    result["lanes"] = state.LANES
    result["avx512"] = bool(flags.PREFER_512)
    result["numpy"] = np.__version__
    try:
        result["threading_layer"] = numba.threading_layer()
    except ValueError:  # no parallel region ran (threads == [1])
        result["threading_layer"] = None
    if save:
        result["saved_to"] = str(machine.save(machine_figures(result), bench=result))
    print(json.dumps(result), file=file, flush=True)
    return result


# the second process of a parallel warm-up: compiles the stage kernels (scheme.stage_faces, stage_cells) into
# the shared Numba cache
_STAGE_COMPILER = ("import json, sys, pipeline; from solver.params import Params; "
                   "from solver.integrate import compile_kernels; "
                   "compile_kernels(Params(*json.loads(sys.argv[1])), 'stage')")


def warm_up(cfg, cells: int = 8, realizations: int = 2, steps: int = 3, threads: int = 1, jobs: int = 1) -> None:
    """Compile every kernel that the runs of ``cfg`` need on a tiny problem with the config's own parameter
    types, so that the Numba cache is filled before a workflow fans out.

    ``threads`` = 1 (the workflow's chunk jobs are single-threaded) compiles the serial entry point only;
    > 1 also compiles the threaded one, which roughly doubles the cold compile time.  ``jobs`` = 2 compiles
    the largest kernels (scheme.stage_faces and stage_cells) in a second process while this one compiles the
    others; the entry point then loads them from the cache and only links them.  If the second process
    fails, its kernel is compiled here: slower, never wrong.
    """
    import subprocess

    from solver.integrate import compile_kernels

    from ..run.parameters import FIELD_CODE, initial_state, solver_params

    prm = solver_params(cfg)
    if jobs > 1:
        child = subprocess.Popen([sys.executable, "-c", _STAGE_COMPILER, json.dumps(list(prm))])
        compile_kernels(prm, "others", len(cfg.analysis.T_ig), len(cfg.output.fields))
        if child.wait() != 0:
            print(f"[hotspots] warmup: the parallel compile exited with {child.returncode}; compiling here",
                  file=sys.stderr, flush=True)
    U = initial_state(cfg, prm)
    keep = list(range(state.NG + min(cells, cfg.grid.cells))) + list(range(U.shape[1] - state.NG, U.shape[1]))
    U = np.ascontiguousarray(np.repeat(U[:, keep, :1], realizations, axis=2))
    field_ids = [FIELD_CODE[f] for f in cfg.output.fields]
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    times = np.array([0.0, steps * prm.cfl * prm.dx / C_EST])
    for n in sorted({1, min(threads, numba.config.NUMBA_NUM_THREADS)}):
        # block=1: the realizations form several work items, so n > 1 compiles the threaded entry point
        integrate(U.copy(), times, prm, field_ids, T_ig, threads=n, block=1)
