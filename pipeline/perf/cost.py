"""Cost of a study before any work: jobs, peak memory per chunk job, output size, CPU time.

The model (each term is what the code allocates, the constants were fitted to the peak RSS of
``hotspots run-chunk`` on the quick study, a paper chunk of 150 realizations and chunks of 40 realizations
with 681 frames on 400 cells and 1361 frames on 200 cells; the test suite checks the quick study and a paper
chunk of dense frames against it within 30 %):

- **peak memory of a chunk job** = ``BASE_BYTES`` (Python, NumPy, Numba with its loaded kernels, netCDF4; a
  chunk job imports no xarray) + ``FRAME_COPIES`` x the saved frames in float64 (``solver.integrate`` fills
  (fields, frames, x, realizations) float64; the NetCDF writer converts one variable at a time) +
  ``ACC_COPIES`` x the exact accumulators (``time_above``, ``longest_above`` and the running interval,
  (T_ig, x, realizations) float64, and ``T_ps_max``, ``T_ps_time_integral``, ``rate_time_integral``,
  ``bed_time``, (x, realizations));  the saved fields are ``output.fields`` plus the always-saved ones
  (``simulate.ALWAYS_SAVED``);
- **steps** per realization = t_end (|u_piston| + c_s) / (cfl dx) + 1, with c_s the solid's
  stiffened-gas sound speed at the initial pressure (the fastest wave on these grids);
- **CPU time** of a chunk job = ``job_fixed_cpu_s`` (start-up, imports, Numba cache loading: paid once per
  job) + grind time x cells x steps x realizations (the solve) + ``output_ns_per_value`` x saved frame values
  (fields x frames x cells x realizations: labelling and the compressed NetCDF write).  The three figures come
  from, in this order: ``HOTSPOTS_GRIND_NS`` (the grind time only, ns per cell, step and realization); this
  machine's ``hotspots bench --save`` (pipeline/perf/machine.py: a chunk job of the paper study timed phase by
  phase, ``hotspots run-chunk --timing``, and F2's grind time scaled by the whole-run F2/F0 ratio of the same
  bench); else the documented defaults, with a note saying so: ``DEFAULT_GRIND_NS[model.flow]`` (F0's
  whole-run grind time on one core of the 2-core development machine, docs/performance.md "Where it stands",
  and F2's scaled by the whole-run F2/F0 ratio measured in one sitting (docs/performance.md, the bed-tracer measurements)
  table: 239.9/151.6 and 226.1/152.1 ns, the larger ratio taken), ``DEFAULT_JOB_FIXED_CPU_S`` and
  ``DEFAULT_OUTPUT_NS_PER_VALUE`` (docs/performance.md, "What a chunk job costs");
- **output size** = chunk files (float32/float64 fields compressed by zlib + shuffle to about
  ``FIELD_COMPRESSION`` of their size, accumulators to ``ACC_COMPRESSION``) + per-sigma products
  (about ``PRODUCT_XT_VARS`` float64 (x, t) variables each) + the summary.

The porosity field is left out: sampling a bed costs well under 1 % of its run whatever the field
(measured on the 800-cell grid of 16 mm: 0.4-1.7 ms per realization for 100 um and 10 um grains of every
type, 11 ms for 1 um Gaussian grains, against ~3 CPU-s of F2), and
the grains add K float64 values per realization, K <= MAX_GRAINS, to no array the model counts.

Available memory is the smaller of ``MemAvailable`` in ``/proc/meminfo`` and the cgroup (v1 or v2) limit.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

BASE_BYTES = 190 * 2**20
FRAME_COPIES = 1.7
ACC_COPIES = 2.0
FIELD_COMPRESSION = 0.31
ACC_COMPRESSION = 0.5
FILE_OVERHEAD_BYTES = 100_000
PRODUCT_XT_VARS = 12
#: F0 whole-run grind time, one core (docs/performance.md, "Where it stands")
F0_GRIND_NS = 58.0
#: F2/F0 whole-run grind-time ratio, the larger of the two pairs of docs/performance.md (the bed-tracer measurements)
F2_OVER_F0 = 239.9 / 151.6
#: documented default grind time (ns per cell, step and realization) per ``model.flow``; F1 is not
#: implemented (config validation refuses it) and would cost F0's flow
DEFAULT_GRIND_NS = {"kapila": F0_GRIND_NS, "kapila_configuration": F0_GRIND_NS,
                    "finite_rate": round(F0_GRIND_NS * F2_OVER_F0, 1)}
#: whole-run grind-time ratio of the pore-shell model (hotspot.model: shell, 16 nodes) to the closure on the paper
#: problem (docs/performance.md, "the pore-shell model in the time loop")
SHELL_OVER_CLOSURE = 2.4
#: CPU s of a chunk job outside its solve and output: start-up, imports, Numba cache loading
#: (docs/performance.md, "What a chunk job costs")
DEFAULT_JOB_FIXED_CPU_S = 2.0
#: CPU ns per saved frame value: labelling and the zlib-compressed NetCDF write (same section)
DEFAULT_OUTPUT_NS_PER_VALUE = 100.0
#: (x, realization) float64 accumulators of a chunk: T_ps_max, T_ps_time_integral, rate_time_integral, bed_time
N_XR_ACCUMULATORS = 4


@dataclass(frozen=True)
class MachineFigures:
    """The per-machine figures of the CPU-time model and where they come from."""

    grind_ns: float
    job_fixed_cpu_s: float
    output_ns_per_value: float
    source: str


def machine_figures(flow: str = "kapila", shell: bool = False) -> MachineFigures:
    """The CPU-time figures for the flow model ``flow`` (module docstring: env, this machine's bench, defaults);
    with ``shell`` (hotspot.model: shell) the grind time times SHELL_OVER_CLOSURE."""
    fig = _flow_figures(flow)
    if not shell:
        return fig
    return MachineFigures(fig.grind_ns * SHELL_OVER_CLOSURE, fig.job_fixed_cpu_s, fig.output_ns_per_value,
                          f"{fig.source}; x {SHELL_OVER_CLOSURE} for the pore-shell model")


def _flow_figures(flow: str) -> MachineFigures:
    """machine_figures of the closure."""
    from . import machine

    stored, note = machine.load()
    if stored is not None and flow in stored["grind_ns"]:
        fig = MachineFigures(float(stored["grind_ns"][flow]), float(stored["job_fixed_cpu_s"]),
                             float(stored["output_ns_per_value"]), note)
    else:
        if stored is not None:
            note = f"no grind time for flow {flow} in the {note}"
        fig = MachineFigures(DEFAULT_GRIND_NS[flow], DEFAULT_JOB_FIXED_CPU_S, DEFAULT_OUTPUT_NS_PER_VALUE,
                             f"documented default for flow {flow} (docs/performance.md; {note})")
    text = os.environ.get("HOTSPOTS_GRIND_NS", "").strip()
    if text:
        try:
            value = float(text)
            if value > 0 and math.isfinite(value):
                return MachineFigures(value, fig.job_fixed_cpu_s, fig.output_ns_per_value,
                                      f"HOTSPOTS_GRIND_NS; job and output figures: {fig.source}")
        except ValueError:
            pass
    return fig


def grind_ns(flow: str = "kapila", shell: bool = False) -> tuple[float, str]:
    """(ns per cell per step per realization, where it comes from) for the flow model ``flow`` (``shell``: the
    pore-shell model)."""
    fig = machine_figures(flow, shell)
    return fig.grind_ns, fig.source


@dataclass(frozen=True)
class Estimate:
    """Cost of one study (one sweep point)."""

    chunk_jobs: int
    chunk_peak_bytes: float
    steps: int
    cpu_seconds_per_chunk: float
    cpu_seconds: float
    output_bytes: float
    chunk_file_bytes: float
    solve_cpu_seconds: float


def _itemsize(cfg) -> int:
    return 4 if cfg.output.dtype == "float32" else 8


def steps_per_realization(cfg) -> int:
    """CFL time steps of one run: t_end (max wave speed) / (cfl dx) + 1, the sound speed that of the solid
    in the undisturbed bed (:func:`pipeline.run.parameters.undisturbed_bed`)."""
    from ..run.parameters import undisturbed_bed

    solid = cfg.materials.solid
    bed = undisturbed_bed(cfg)
    c_s = math.sqrt(max(solid.gamma * (bed.p + solid.p_inf) / bed.rho_s, 0.0))  # m s-1
    speeds = [abs(s.velocity or 0.0) for s in (cfg.boundary.left, cfg.boundary.right)]
    if cfg.initial.type == "uniform":
        speeds.append(abs(cfg.initial.u or 0.0))
    # CFL steps; only the last step is cut (to land on t_end), the output times cut none
    return int(cfg.time.t_end * (max(speeds) + c_s) / (cfg.model.cfl * cfg.dx)) + 1


def _frames(cfg) -> int:
    """Saved frames of a run: those of :func:`pipeline.run.parameters.output_times`."""
    from ..run.parameters import output_times

    return int(output_times(cfg).size)


def estimate(cfg) -> Estimate:
    """The cost of one (non-sweep) study."""
    nx, nt, nT = cfg.grid.cells, _frames(cfg), len(cfg.analysis.T_ig)
    from ..run.netcdf import ALWAYS_SAVED, saved_fields

    nf = len(set(cfg.output.fields) | set(ALWAYS_SAVED))  # written by a chunk
    # a deterministic run (no porosity block) is one realization, whatever the monte_carlo block says
    nr = min(cfg.monte_carlo.chunk_size, cfg.monte_carlo.realizations) if cfg.porosity is not None else 1
    n_sigma = len(cfg.porosity.sigma) if cfg.porosity is not None else 1
    frames64 = 8.0 * len(saved_fields(cfg)) * nt * nx * nr  # recorded (the energy audit's fields too)
    acc64 = 8.0 * (3 * nT + N_XR_ACCUMULATORS) * nx * nr
    peak = BASE_BYTES + FRAME_COPIES * frames64 + ACC_COPIES * acc64
    steps = steps_per_realization(cfg)
    fig = machine_figures(cfg.model.flow, cfg.hotspot.model == "shell")
    realizations = cfg.monte_carlo.realizations if cfg.porosity is not None else 1
    n_chunks = cfg.n_chunks() if cfg.porosity is not None else 1

    def job_cpu(r):  # a chunk job of r realizations
        return fig.job_fixed_cpu_s + 1e-9 * r * (fig.grind_ns * nx * steps + fig.output_ns_per_value * nf * nt * nx)

    cpu_chunk = job_cpu(nr)
    # every chunk is full but the last one (Config.chunk_realizations)
    last = realizations - (n_chunks - 1) * nr
    cpu = ((n_chunks - 1) * cpu_chunk + job_cpu(last)) * n_sigma
    solve = fig.grind_ns * 1e-9 * nx * steps * realizations * n_sigma
    chunk_file = (FIELD_COMPRESSION * _itemsize(cfg) * nf * nt * nx * nr
                  + ACC_COMPRESSION * 8.0 * (2 * nT + N_XR_ACCUMULATORS) * nx * nr + FILE_OVERHEAD_BYTES)
    per_r = (FIELD_COMPRESSION * _itemsize(cfg) * nf * nt * nx
             + ACC_COMPRESSION * 8.0 * (2 * nT + N_XR_ACCUMULATORS) * nx)
    chunks_total = (per_r * realizations + FILE_OVERHEAD_BYTES * n_chunks) * n_sigma
    products = n_sigma * (PRODUCT_XT_VARS * 8.0 * nx * nt + FILE_OVERHEAD_BYTES) + FILE_OVERHEAD_BYTES
    return Estimate(n_chunks * n_sigma, peak, steps, cpu_chunk, cpu, chunks_total + products, chunk_file, solve)


@dataclass(frozen=True)
class StudyEstimate:
    """Cost of a study or a sweep (the sum over its points; memory: the largest chunk job)."""

    points: int
    jobs: int
    chunk_jobs: int
    chunk_peak_bytes: float
    output_bytes: float
    cpu_seconds: float
    grind_ns: float
    grind_source: str
    available_bytes: float | None
    job_fixed_cpu_s: float = DEFAULT_JOB_FIXED_CPU_S
    output_ns_per_value: float = DEFAULT_OUTPUT_NS_PER_VALUE

    def lines(self) -> list[str]:
        avail = "unknown" if self.available_bytes is None else _size(self.available_bytes)
        return [
            f"cost: {self.jobs} jobs ({self.chunk_jobs} chunk jobs{f' over {self.points} sweep points' if self.points > 1 else ''}); "
            f"peak memory per chunk job ~{_size(self.chunk_peak_bytes)} (available here: {avail}); "
            f"output ~{_size(self.output_bytes)}; CPU time ~{_duration(self.cpu_seconds)} "
            f"(grind time {self.grind_ns:g} ns per cell, step and realization, {self.job_fixed_cpu_s:.3g} s per job, "
            f"{self.output_ns_per_value:.3g} ns per saved value: {self.grind_source})",
        ]

    def too_big(self) -> str | None:
        """The one-line refusal when a chunk job needs more memory than this machine has, else None."""
        if self.available_bytes is not None and self.chunk_peak_bytes > self.available_bytes:
            return (f"monte_carlo.chunk_size/grid.cells: a chunk job needs about {_size(self.chunk_peak_bytes)}, "
                    f"more than the {_size(self.available_bytes)} available; lower monte_carlo.chunk_size, "
                    f"grid.cells or the saved frames (time.output_interval, output.fields)")
        return None


def estimate_study(cfg) -> StudyEstimate:
    points = cfg.points() if getattr(cfg, "sweep", None) is not None else [cfg]
    ests = [estimate(p) for p in points]
    chunk_jobs = sum(e.chunk_jobs for e in ests)
    n_sigma = [len(p.porosity.sigma) if p.porosity is not None else 1 for p in points]
    # warmup, reduce per sigma, summarize, figures per point; sweep summary and figures
    jobs = chunk_jobs + sum(3 + n for n in n_sigma) + (2 if len(points) > 1 or cfg.sweep is not None else 0)
    # a sweep over model.flow names its slowest flow's grind time
    fig = max((machine_figures(p.model.flow, p.hotspot.model == "shell") for p in points),
              key=lambda f: f.grind_ns)
    return StudyEstimate(len(points), jobs, chunk_jobs, max(e.chunk_peak_bytes for e in ests),
                         sum(e.output_bytes for e in ests), sum(e.cpu_seconds for e in ests), fig.grind_ns,
                         fig.source, available_memory(), fig.job_fixed_cpu_s, fig.output_ns_per_value)


def available_memory() -> float | None:
    """Bytes this process can still allocate: MemAvailable, capped by a cgroup limit; None if unknown."""
    values = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    values.append(float(line.split()[1]) * 1024)
                    break
    except OSError:
        pass
    for path, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(path) as fh:
                text = fh.read().strip()
            if text != "max" and float(text) < 2**60:
                used = 0.0
                try:
                    with open(usage) as fh:
                        used = float(fh.read().strip())
                except (OSError, ValueError):
                    pass
                values.append(float(text) - used)
        except (OSError, ValueError):
            continue
    return min(values) if values else None


def _size(b: float) -> str:
    for unit, k in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if b >= k:
            return f"{b / k:.3g} {unit}"
    return f"{b:.0f} B"


def _duration(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    if s >= 60:
        return f"{s / 60:.3g} min"
    return f"{s:.3g} s"


# ----------------------------------------------------------------------------------------------------
# Queue limits of the workflow's jobs (the Snakefile's ``resources``; the SLURM profile turns them into
# --time and --mem).  Limits, not predictions: a job that needs more is killed, one that needs less is not.
# ----------------------------------------------------------------------------------------------------

#: a job's queue limit is this many times its estimated wall time, plus QUEUE_MARGIN_MIN
QUEUE_FACTOR = 3.0
QUEUE_MARGIN_MIN = 5


def queue_minutes(cpu_seconds: float, threads: int = 1) -> int:
    """The queue limit (min) of a job of ``cpu_seconds`` spread over ``threads`` cores:
    ``QUEUE_FACTOR`` x its wall time + ``QUEUE_MARGIN_MIN``, never below ``QUEUE_MARGIN_MIN``."""
    wall = cpu_seconds / max(int(threads), 1)
    return max(QUEUE_MARGIN_MIN, int(QUEUE_FACTOR * wall / 60.0) + QUEUE_MARGIN_MIN)


def solve_cpu_seconds(cfg, runs: int) -> float:
    """CPU s of ``runs`` solver runs of ``cfg`` (the solve only: grind time x cells x steps x runs)."""
    grind = grind_ns(cfg.model.flow, cfg.hotspot.model == "shell")[0]
    return grind * 1e-9 * cfg.grid.cells * steps_per_realization(cfg) * runs


def job_cpu_seconds(cfg, runs: int) -> float:
    """CPU s of one job that makes ``runs`` solver runs of ``cfg``: the fixed start-up cost plus the solves."""
    return machine_figures(cfg.model.flow).job_fixed_cpu_s + solve_cpu_seconds(cfg, runs)


def _values_per_sigma(cfg) -> float:
    from ..run.netcdf import ALWAYS_SAVED

    nf = len(set(cfg.output.fields) | set(ALWAYS_SAVED))
    realizations = cfg.monte_carlo.realizations if cfg.porosity is not None else 1
    return float(nf * _frames(cfg) * cfg.grid.cells * realizations)


#: Python with xarray, dask, scipy and matplotlib loaded: the base of the jobs that read products (peak RSS of
#: the paper study's jobs: reduce of one sigma 457 MiB, figures 325 MiB, summarize 188 MiB; docs/performance.md)
READER_BASE_BYTES = 320 * 2**20
#: the memory limit of a reading job is this many times its estimate (a limit, not a prediction)
READER_MEM_MARGIN = 1.25


def reduce_job(cfg) -> tuple[int, int]:
    """(mem_mb, queue minutes) of ``hotspots reduce`` for one sigma: it reads every saved value of the sigma's
    chunks once, ``products.ensemble.BLOCK_REALIZATIONS`` realizations at a time (three float64 copies of a
    block: the read, the promotion, the sums), at the per-value rate of the chunk writer."""
    from ..products.ensemble import BLOCK_REALIZATIONS

    values = _values_per_sigma(cfg)
    realizations = cfg.monte_carlo.realizations if cfg.porosity is not None else 1
    block = values / max(realizations, 1) * min(BLOCK_REALIZATIONS, realizations)
    mem = READER_BASE_BYTES + 3 * 8.0 * block + PRODUCT_XT_VARS * 8.0 * cfg.grid.cells * _frames(cfg)
    fig = machine_figures(cfg.model.flow)
    cpu = fig.job_fixed_cpu_s + 1e-9 * fig.output_ns_per_value * values
    return int(READER_MEM_MARGIN * mem / 2**20) + 1, queue_minutes(cpu)


def products_job(cfg) -> tuple[int, int]:
    """(mem_mb, queue minutes) of a job that reads the per-sigma products of ``cfg`` whole (summarize,
    figures): the products' (x, t) variables in float64, twice, at the chunk writer's per-value rate."""
    n_sigma = len(cfg.porosity.sigma) if cfg.porosity is not None else 1
    values = n_sigma * PRODUCT_XT_VARS * cfg.grid.cells * _frames(cfg)
    fig = machine_figures(cfg.model.flow)
    cpu = fig.job_fixed_cpu_s + 1e-9 * fig.output_ns_per_value * values
    return int(READER_MEM_MARGIN * (READER_BASE_BYTES + 2 * 8.0 * values) / 2**20) + 1, queue_minutes(cpu)
