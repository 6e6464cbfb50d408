"""Global sensitivity analysis: which uncertain input moves a per-realization quantity (docs/sensitivity.md).

The study is the ``sensitivity`` block of the config (design.md 3).  Sampling and indices are SALib's:

- **Sobol' indices** (``method: sobol``): the Saltelli design on a scrambled Sobol' sequence
  (``SALib.sample.sobol.sample``, no second order), N base samples of G + 2 runs each (A, the G matrices
  AB_g with group g taken from B, and B), and the first-order and total indices with bootstrap confidence
  intervals (``SALib.analyze.sobol.analyze``: the Saltelli et al. 2010 estimators; the interval is z times
  the standard deviation of the index over resamples of the base samples).  G counts groups: every input is
  its own group unless the config names a ``group``.  **Convergence**: the first N/2 base samples of the
  N-sample design are the design of N/2 (the same scrambled sequence, one block of runs per base sample), so
  the indices at N/2 come from the same runs; an index is ``converged`` where it moved by at most
  ``sensitivity.tolerance`` between N/2 and N and its interval half-width at N is at most the tolerance.
- **Morris screening** (``method: morris``): N trajectories of G + 1 runs on ``levels`` grid levels
  (``SALib.sample.morris.sample``) and mu, mu*, sigma with a bootstrap interval of mu*
  (``SALib.analyze.morris.analyze``).

**The microstructure as one input.**  With ``microstructure: true`` the standard normals behind the porosity
field (one per cell, or per grain of a physical bed, mapped to alpha_s by
:func:`pipeline.run.fields.porosity_from_normals`, as in subset simulation) are one group.  SALib carries it as one more variable ``microstructure``, uniform on [0, 1):
its value u, with the index b of the base sample (Sobol') or trajectory (Morris) the run belongs to, seeds the
normals, ``SeedSequence(seed, spawn_key=(MICROSTRUCTURE_TAG, b, bits of u))`` (:func:`bed_normals`).  The
runs that take the group from the same matrix row therefore share one bed, and every other pair of rows has
independent beds: exactly the design with all the normals as columns of the matrix, swapped as a group,
without storing them.  Its index is the share of the variance that a different bed of the same statistics
explains.  A correlated field outside ``porosity.bounds`` is redrawn from the same stream, which gives the
rejection sampler's law (pipeline/run/fields.py).  Without the microstructure every run has the mean bed.

**The runs.**  A run is one realization of the study with the sampled inputs applied to the config
(:func:`sample_config`; ``porosity.sigma`` becomes the one value the field uses) and its bed.  The solver's
constants are one per batch (solver/params.py), so the runs of a chunk job are grouped by their resolved
config: each group is one batch of the lane kernels, and the runs of a base sample that differ only in the
bed (A and AB_microstructure; the two points of a Morris step along the microstructure) share one.  Most
groups are one run; a batch is padded to whole SIMD vectors (solver/state.py VECTOR_LANES), so a run costs
about as much as VECTOR_LANES realizations of a full batch, and the mean bed that gives the front level rides
in the padding (:func:`pipeline.rare.study.evaluate_fields` ``with_mean_bed``).  A realization's bits do not
depend on its batch, so the results do not depend on the chunking or the order of the jobs.

**Quantities** (config.SOLVER_QUANTITIES), computed by their owners: ``peak_T_ps`` (K, the maximum over bed
cells and every step of T_ps, the accumulator of the rare-event performance T_ps_max), ``front_peak`` (K, the
front-following probe of subset simulation: the peak T_ps within analysis.probe.front_window of the run's own
front at t_h, the front level from the mean bed of the run's config), ``residence_time`` (s, the longest
contiguous time any bed cell spends above ``sensitivity.T_ig``, pipeline.products.blocks.residence_time),
``rate_integral`` (m, pipeline.products.blocks.rate_integral) and its natural logarithm ``log_rate_integral`` (the rate
integral spans many decades, so a few runs carry its variance; the indices of its logarithm say which input
moves its order of magnitude).  The analytic test models have one quantity ``y``:
``ishigami`` (sin x1 + a sin^2 x2 + b x3^4 sin x1, a = 7, b = 0.1) and ``linear`` (the sum of the inputs, plus
the first standard normal of the bed with the microstructure).

A run that fails (status != 0) or gives a non-finite quantity drops its whole block (base sample or
trajectory) from that quantity's indices; the product counts them and fails (exit 3) above
monte_carlo.max_failed_fraction of the runs.
"""
from __future__ import annotations

import math
import textwrap
import time as _time
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..config import ANALYTIC_QUANTITIES, SOLVER_QUANTITIES, config_from_dict
from ..errors import check_failed_fraction
from ..run.fields import MAX_ATTEMPTS, field_normals, porosity_from_normals
from ..run.netcdf import global_attrs

__all__ = ["MICROSTRUCTURE", "Design", "RunSpec", "run_spec", "residence_threshold", "design", "n_chunks", "chunk_blocks", "bed_normals", "sample_config",
           "field_from_normals", "n_normals", "evaluate_runs", "evaluate_realization", "chunk_dataset", "sensitivity_product",
           "plot_sensitivity", "quantities", "estimate_cost", "ISHIGAMI_A", "ISHIGAMI_B"]

#: SALib name and group of the microstructure variable.
MICROSTRUCTURE = "microstructure"
#: First spawn-key word of the microstructure streams (distinct from the Monte Carlo keys (sigma_index,
#: realization) and the subset-simulation keys, whose first word is a sigma index).
MICROSTRUCTURE_TAG = 0x53454E53
#: Spawn key of the design's seeds: (tag, 0) the SALib sample, (tag, 1) the bootstrap of the intervals.
DESIGN_TAG = 0x53454E54
ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1
_SALIB_DIST = {"uniform": "unif", "log_uniform": "logunif", "normal": "norm", "truncated_normal": "truncnorm"}
QUANTITY_META = {
    "peak_T_ps": ("K", "peak T_ps of the realization (maximum over bed cells and every step)"),
    "front_peak": ("K", "front-following probe: peak T_ps within analysis.probe.front_window of the realization's "
                        "own front at t_h (front level from the mean bed)"),
    "residence_time": ("s", "longest contiguous time any bed cell spends with T_ps > sensitivity.T_ig"),
    "rate_integral": ("m", "integral of the reaction rate over time and over the bed length"),
    "log_rate_integral": ("1", "natural logarithm of rate_integral in m"),
    "y": ("1", "output of the analytic test model"),
}


def quantities(cfg) -> tuple[str, ...]:
    """The quantities of the study: ``sensitivity.quantities``, or every quantity of its model."""
    s = cfg.sensitivity
    if s.quantities is not None:
        return s.quantities
    return SOLVER_QUANTITIES if s.model == "solver" else ANALYTIC_QUANTITIES


@dataclass(frozen=True)
class RunSpec:
    """What a run needs besides its input values and its bed: the model, the names of its inputs (config key
    paths for the solver), the quantities, the threshold of residence_time (None: analysis.T_ig[0]) and the
    index of the porosity.sigma its field uses."""

    model: str = "solver"
    keys: tuple[str, ...] = ()
    quantities: tuple[str, ...] = SOLVER_QUANTITIES
    T_ig: float | None = None
    sigma_index: int = 0


def run_spec(cfg) -> RunSpec:
    """The RunSpec of the study's sensitivity block."""
    s = cfg.sensitivity
    return RunSpec(s.model, tuple(name for name, _ in s.inputs), quantities(cfg), s.T_ig, s.sigma_index)


def _seed(cfg) -> int:
    s = cfg.sensitivity
    return int(s.seed if s.seed is not None else cfg.monte_carlo.seed)


def _design_seed(cfg, word: int) -> int:
    """A positive 32-bit seed for SALib from (seed, DESIGN_TAG, word) (SALib's bootstrap treats 0 as no seed)."""
    state = np.random.SeedSequence(_seed(cfg), spawn_key=(DESIGN_TAG, word)).generate_state(1)[0]
    return int(state) or 1


@dataclass
class Design:
    """The SALib problem and sample matrix of a study.

    ``X`` (runs, D): every run's inputs (the microstructure variable last); ``block``: runs per base sample
    (Sobol': G + 2) or trajectory (Morris: G + 1); ``groups``: the index names (SALib order).
    """

    problem: dict
    X: np.ndarray
    block: int
    names: list
    groups: list
    micro: int | None  # column of the microstructure variable

    @property
    def n_blocks(self) -> int:
        return self.X.shape[0] // self.block


def _problem(cfg) -> dict:
    s = cfg.sensitivity
    names, bounds, dists, groups = [], [], [], []
    for name, spec in s.inputs:
        names.append(name)
        dists.append(_SALIB_DIST[spec.distribution])
        if spec.distribution in ("uniform", "log_uniform"):
            bounds.append(list(spec.bounds))
        elif spec.distribution == "normal":
            bounds.append([spec.mean, spec.sd])
        else:
            bounds.append([spec.bounds[0], spec.bounds[1], spec.mean, spec.sd])
        groups.append(spec.group or name)
    if s.microstructure:
        names.append(MICROSTRUCTURE)
        dists.append("unif")
        bounds.append([0.0, 1.0])
        groups.append(MICROSTRUCTURE)
    problem = {"num_vars": len(names), "names": names, "bounds": bounds, "dists": dists}
    if any(spec.group for _, spec in s.inputs):
        problem["groups"] = groups
    return problem


def design(cfg) -> Design:
    """The study's SALib problem and its sample matrix (the same bits in every job: seeded from the config)."""
    s = cfg.sensitivity
    problem = _problem(cfg)
    group_names = list(dict.fromkeys(problem.get("groups", problem["names"])))
    G = len(group_names)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib's notes on the sequence; N is a power of 2 (config)
        if s.method == "sobol":
            from SALib.sample import sobol

            X = sobol.sample(dict(problem), s.N, calc_second_order=False, scramble=True,
                             seed=_design_seed(cfg, 0))
            block = G + 2
        else:
            from SALib.sample import morris

            X = morris.sample(dict(problem), s.N, num_levels=s.levels, seed=_design_seed(cfg, 0))
            block = G + 1
    micro = problem["names"].index(MICROSTRUCTURE) if s.microstructure else None
    return Design(problem, np.ascontiguousarray(X, dtype=np.float64), block, list(problem["names"]), group_names,
                  micro)


def n_chunks(cfg) -> int:
    """Chunk jobs of the study: ``ceil(N / chunk_size)`` (whole base samples or trajectories per job)."""
    s = cfg.sensitivity
    return -(-s.N // s.chunk_size)


def chunk_blocks(cfg, chunk: int) -> range:
    """The base samples (or trajectories) of chunk ``chunk``."""
    s = cfg.sensitivity
    if not 0 <= chunk < n_chunks(cfg):
        raise ValueError(f"--chunk: expected 0..{n_chunks(cfg) - 1}, got {chunk}")
    return range(chunk * s.chunk_size, min((chunk + 1) * s.chunk_size, s.N))


# --------------------------------------------------------------------------------------------------
# One run: its config and its bed
# --------------------------------------------------------------------------------------------------


def _set(d: dict, keys, value) -> None:
    for key in keys[:-1]:
        d = d.setdefault(key, {})
    d[keys[-1]] = value


def sample_config(cfg, values, sigma_index: int = 0) -> object:
    """The config of one run: ``values`` (config key path -> value) applied to ``cfg``, whose porosity.sigma
    becomes the one value the field uses (porosity.sigma[sigma_index], or the sampled sigma), without the
    sensitivity block.  Raises ConfigError for a value its key refuses."""
    d = cfg.to_dict()
    d.pop("sensitivity", None)
    if cfg.porosity is not None:
        d["porosity"]["sigma"] = [cfg.porosity.sigma[sigma_index]]
    for name, value in values.items():
        keys = name.split(".")
        _set(d, keys, [float(value)] if name == "porosity.sigma" else float(value))
    return config_from_dict(d)


def n_normals(cfg) -> int:
    """The standard normals of one bed: one per cell, or per grain of a physical bed (pipeline.run.fields.field_normals);
    grid.cells without a porosity block (the analytic models)."""
    if cfg.porosity is None:
        return int(cfg.grid.cells)
    return field_normals(cfg.porosity, cfg.grid.cells, cfg.grid.length)


def field_from_normals(run_cfg, z):
    """alpha_s (grid.cells,) of the standard normals ``z`` (:func:`n_normals`) under the run's porosity (its one
    sigma), and whether the field lies in porosity.bounds (always for white noise;
    pipeline.run.fields.porosity_from_normals, per cell or per grain of a physical bed)."""
    por = run_cfg.porosity
    alpha, inside = porosity_from_normals(np.asarray(z, float)[None, :], por.mean, por.sigma[0], por.field.type,
                                          por.field.correlation_length, run_cfg.dx, tuple(por.bounds),
                                          grain_size=por.field.grain_size, length=run_cfg.grid.length,
                                          cells=run_cfg.grid.cells)
    return alpha[0], bool(inside[0])


def bed_normals(cfg, block: int, u: float, run_cfg=None) -> np.ndarray:
    """The standard normals (:func:`n_normals` of the run's config) of the bed of block ``block`` whose
    microstructure variable is ``u``.

    Stream ``SeedSequence(seed, spawn_key=(MICROSTRUCTURE_TAG, block, high and low 32 bits of u))``.  With a
    correlated field (``run_cfg``: the run's config) a draw whose field leaves porosity.bounds is replaced by the
    next one of the stream, the law of the rejection sampler (pipeline.run.fields.sample_porosity)."""
    bits = int(np.float64(u).view(np.uint64))
    seq = np.random.SeedSequence(_seed(cfg), spawn_key=(MICROSTRUCTURE_TAG, int(block), bits >> 32,
                                                        bits & 0xFFFFFFFF))
    rng = np.random.Generator(np.random.PCG64(seq))
    nx = n_normals(run_cfg if run_cfg is not None else cfg)
    correlated = run_cfg is not None and run_cfg.porosity is not None and run_cfg.porosity.field.type != "white_noise"
    for _ in range(MAX_ATTEMPTS + 1):
        z = rng.standard_normal(nx)
        if not correlated or field_from_normals(run_cfg, z)[1]:
            return z
    raise ValueError(f"no field inside porosity.bounds after {MAX_ATTEMPTS} draws (block {block}); widen the "
                     "bounds or reduce sigma")


# --------------------------------------------------------------------------------------------------
# Evaluation of runs
# --------------------------------------------------------------------------------------------------


def residence_threshold(cfg, spec: RunSpec) -> float:
    """The threshold (K) of residence_time: spec.T_ig, or the first of analysis.T_ig."""
    return float(spec.T_ig if spec.T_ig is not None else cfg.analysis.T_ig[0])


def evaluate_runs(cfg, spec: RunSpec, values: np.ndarray, beds, threads: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Quantities (runs, Q) and status (runs,) of runs with inputs ``values`` (runs, inputs; spec.keys in order)
    and beds ``beds`` (a list of standard-normal vectors, or None entries for the mean bed).

    Solver runs are grouped by their resolved config, one batch of the lane kernels per group
    (:func:`pipeline.rare.study.evaluate_fields`, the mean bed as one more lane for the front level)."""
    names = spec.quantities
    n = values.shape[0]
    keys = spec.keys
    out = np.full((n, len(names)), np.nan)
    status = np.zeros(n, dtype=np.int32)
    if spec.model != "solver":
        x = values
        if spec.model == "ishigami":
            y = np.sin(x[:, 0]) + ISHIGAMI_A * np.sin(x[:, 1]) ** 2 + ISHIGAMI_B * x[:, 2] ** 4 * np.sin(x[:, 0])
        else:
            y = x.sum(axis=1) + np.array([0.0 if z is None else z[0] for z in beds])
        out[:, 0] = y
        return out, status
    from ..rare.study import evaluate_fields, mean_bed

    run_cfgs = [sample_config(cfg, dict(zip(keys, row)), spec.sigma_index) for row in values]
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(run_cfgs):
        groups.setdefault(c.to_yaml(), []).append(i)
    T_res = residence_threshold(cfg, spec)
    for members in groups.values():
        c = run_cfgs[members[0]]
        cols = [mean_bed(c)[:, 0] if beds[i] is None else field_from_normals(c, beds[i])[0] for i in members]
        res = evaluate_fields(c, np.stack(cols, axis=1), threads, with_mean_bed=True)
        ok = res["status"] == 0
        for j, q in enumerate(names):
            if q == "peak_T_ps":
                v = res["T_ps_max"]
            elif q == "front_peak":
                v = res["front_probe"]
            elif q == "residence_time":
                v = res["residence_time"][list(c.analysis.T_ig).index(T_res)]
            elif q == "rate_integral":
                v = res["rate_integral"]
            else:  # math.log per value: numpy's vector log may differ in the last bit between the body and the tail
                v = np.array([math.log(x) if x > 0 else math.nan for x in res["rate_integral"]])
            out[members, j] = np.where(ok & np.isfinite(v), v, np.nan)
        status[members] = res["status"]
    return out, status


def _runs(cfg, spec: RunSpec, dz: Design, rows) -> tuple[np.ndarray, list]:
    """Inputs (runs, inputs) and beds of the design rows ``rows``."""
    k = len(spec.keys)
    values = dz.X[rows, :k]
    beds = []
    for r in rows:
        if dz.micro is None:
            beds.append(None)
            continue
        block, u = r // dz.block, dz.X[r, dz.micro]
        run_cfg = (sample_config(cfg, dict(zip(spec.keys, dz.X[r, :k])), spec.sigma_index)
                   if spec.model == "solver" else None)
        beds.append(bed_normals(cfg, block, u, run_cfg))
    return values, beds


def evaluate_realization(cfg, spec: RunSpec, values, z, threads: int = 1) -> tuple[np.ndarray, int]:
    """The quantities (Q,) and status of one realization: the inputs ``values`` (spec.keys in order, applied like
    a sensitivity run's) and the field of the standard normals ``z`` (:func:`n_normals`), or the mean bed for None: one
    run of :func:`evaluate_runs` (the model server's call).  ValueError for normals whose field leaves
    porosity.bounds."""
    row = np.asarray(values, float).reshape(1, len(spec.keys))
    if spec.model == "solver" and z is not None:
        run_cfg = sample_config(cfg, dict(zip(spec.keys, row[0])), spec.sigma_index)
        if np.size(z) != n_normals(run_cfg):
            raise ValueError(f"normals: expected {n_normals(run_cfg)} standard normals, got {np.size(z)}")
        if not field_from_normals(run_cfg, z)[1]:
            raise ValueError("the standard normals give a field outside porosity.bounds")
    q, st = evaluate_runs(cfg, spec, row, [None if z is None else np.asarray(z, float)], threads)
    return q[0], int(st[0])


# --------------------------------------------------------------------------------------------------
# Chunk files
# --------------------------------------------------------------------------------------------------


def _design_coords(cfg, dz: Design, rows):
    return {
        "run": ("run", np.asarray(rows, dtype=np.int64), {"units": "1", "long_name": "row of the design matrix"}),
        "parameter": ("parameter", np.array(dz.names, dtype=object),
                      {"long_name": "SALib variable: a config key path, an input name, or microstructure"}),
        "quantity": ("quantity", np.array(quantities(cfg), dtype=object), {"long_name": "per-realization quantity"}),
    }


def chunk_dataset(cfg, chunk: int, threads: int = 1) -> xr.Dataset:
    """The runs of chunk ``chunk``: their inputs, quantities and status, dims (run, parameter / quantity)."""
    dz = design(cfg)
    blocks = chunk_blocks(cfg, chunk)
    rows = np.arange(blocks.start * dz.block, blocks.stop * dz.block)
    spec = run_spec(cfg)
    values, beds = _runs(cfg, spec, dz, rows)
    t0 = _time.perf_counter()
    q, status = evaluate_runs(cfg, spec, values, beds, threads)
    wall = _time.perf_counter() - t0
    data = {
        "inputs": (("run", "parameter"), dz.X[rows], {"units": "1", "long_name": "the run's values of the SALib "
                   "variables (SI units of each key; microstructure: the variable that seeds the bed's normals)"}),
        "values": (("run", "quantity"), q, {"units": "1", "long_name": "the run's quantities (units: attribute "
                                            "quantity_units); NaN where the run failed"}),
        "status": (("run",), status, {"units": "1", "long_name": "solver status of the run (0 ok)"}),
        "block": (("run",), rows // dz.block, {"units": "1", "long_name": "base sample (sobol) or trajectory "
                                                                       "(morris) of the run"}),
    }
    ds = xr.Dataset(data, coords=_design_coords(cfg, dz, rows),
                    attrs=global_attrs(cfg, f"hotspots sensitivity chunk {chunk}"))
    ds.attrs.update({"chunk": chunk, "wall_time_s": wall,
                     "quantity_units": " ".join(QUANTITY_META[n][0] for n in quantities(cfg))})
    return ds


# --------------------------------------------------------------------------------------------------
# The product
# --------------------------------------------------------------------------------------------------


def _gather(cfg, dz: Design, files) -> tuple[np.ndarray, np.ndarray]:
    """Quantities (runs, Q) and status (runs,) of every run, from the chunk files (each run exactly once)."""
    n = dz.X.shape[0]
    Y = np.full((n, len(quantities(cfg))), np.nan)
    status = np.full(n, -1, dtype=np.int64)
    seen = np.zeros(n, dtype=bool)
    for f in files:
        with xr.open_dataset(f) as ds:
            rows = ds.run.values
            if (list(ds.quantity.values) != list(quantities(cfg)) or rows.max(initial=-1) >= n
                    or not np.array_equal(ds.inputs.values, dz.X[rows])):
                raise ValueError(f"{f}: not a chunk of this sensitivity study (its design or quantities differ); "
                                 "rerun the chunks")
            if seen[rows].any():
                raise ValueError(f"{f}: runs already read from another chunk file")
            seen[rows] = True
            Y[rows] = ds["values"].values
            status[rows] = ds.status.values
    if not seen.all():
        raise ValueError(f"the chunk files hold {int(seen.sum())} of the {n} runs of the study")
    return Y, status


def _kept_blocks(y: np.ndarray, status: np.ndarray, block: int) -> np.ndarray:
    good = (status == 0) & np.isfinite(y)
    return np.flatnonzero(good.reshape(-1, block).all(axis=1))


def _rows(blocks: np.ndarray, block: int) -> np.ndarray:
    return (blocks[:, None] * block + np.arange(block)[None, :]).ravel()


def _sobol(cfg, dz: Design, y: np.ndarray, blocks: np.ndarray) -> dict:
    from SALib.analyze import sobol

    s = cfg.sensitivity
    G = len(dz.groups)
    nan = {k: np.full(G, np.nan) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    v = y[_rows(blocks, dz.block)]
    if blocks.size < 2 or not np.ptp(v) > 0:
        return nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = sobol.analyze(dict(dz.problem), v, calc_second_order=False, num_resamples=s.resamples,
                          conf_level=s.confidence, seed=_design_seed(cfg, 1))
    return {k: np.asarray(r[k], float) for k in nan}


def _morris(cfg, dz: Design, y: np.ndarray, blocks: np.ndarray) -> dict:
    from SALib.analyze import morris

    s = cfg.sensitivity
    G = len(dz.groups)
    nan = {k: np.full(G, np.nan) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
    rows = _rows(blocks, dz.block)
    if blocks.size < 2:
        return nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = morris.analyze(dict(dz.problem), dz.X[rows], y[rows], num_resamples=s.resamples,
                           conf_level=s.confidence, num_levels=s.levels, seed=_design_seed(cfg, 1))
    return {k: np.asarray(r[k], float) for k in nan}


def sensitivity_product(cfg, files) -> xr.Dataset:
    """``products/sensitivity.nc`` from the chunk files: dims (input, quantity), where ``input`` names the
    indices' groups (SALib order: the inputs, then the microstructure).  Raises ValueError for chunk files
    that do not make up the study, NumericalFailure above monte_carlo.max_failed_fraction of failed runs."""
    s = cfg.sensitivity
    dz = design(cfg)
    Y, status = _gather(cfg, dz, files)
    names = list(quantities(cfg))
    n_runs = Y.shape[0]
    n_failed = int((status != 0).sum())
    check_failed_fraction(status, cfg.monte_carlo.max_failed_fraction, "sensitivity runs failed")
    G, Q = len(dz.groups), len(names)
    dims = ("input", "quantity")
    conf = f"{s.confidence:.0%}"
    used = np.zeros(Q, dtype=np.int64)
    data: dict = {}
    ab = np.r_[0, dz.block - 1] if s.method == "sobol" else np.arange(dz.block)
    mean = np.full(Q, np.nan)
    var = np.full(Q, np.nan)
    if s.method == "sobol":
        keys = ("S1", "S1_conf", "ST", "ST_conf")
        full = {k: np.full((G, Q), np.nan) for k in keys}
        half = {k: np.full((G, Q), np.nan) for k in keys}
        used_half = np.zeros(Q, dtype=np.int64)
        for j in range(Q):
            kept = _kept_blocks(Y[:, j], status, dz.block)
            used[j] = kept.size
            kept_half = kept[kept < s.N // 2]
            used_half[j] = kept_half.size
            for k, v in _sobol(cfg, dz, Y[:, j], kept).items():
                full[k][:, j] = v
            for k, v in _sobol(cfg, dz, Y[:, j], kept_half).items():
                half[k][:, j] = v
            sel = Y[_rows(kept, dz.block)].reshape(-1, dz.block, Q)[:, ab, j]
            mean[j], var[j] = (sel.mean(), sel.var()) if sel.size else (np.nan, np.nan)
        what = {"S1": "first-order Sobol' index", "ST": "total Sobol' index"}
        for k in ("S1", "ST"):
            data[k] = (dims, full[k], {"units": "1", "long_name": f"{what[k]} (share of the variance of the quantity)",
                                       "ancillary_variables": f"{k}_conf"})
            data[f"{k}_conf"] = (dims, full[f"{k}_conf"], {
                "units": "1", "long_name": f"half-width of the {conf} bootstrap confidence interval of {k}: z times "
                                           "the standard deviation of the index over resamples of the base samples"})
            data[f"{k}_half"] = (dims, half[k], {"units": "1", "long_name": f"{k} from the first N/2 base samples"})
            data[f"{k}_half_conf"] = (dims, half[f"{k}_conf"], {"units": "1", "long_name": f"interval half-width of "
                                                                                       f"{k}_half"})
        conv = np.ones((G, Q), dtype=bool)
        for k in ("S1", "ST"):
            conv &= (np.abs(full[k] - half[k]) <= s.tolerance) & (full[f"{k}_conf"] <= s.tolerance)
        data["converged"] = (dims, conv.astype(np.int8), {
            "units": "1", "long_name": f"1 where S1 and ST moved by at most sensitivity.tolerance = {s.tolerance:g} "
                                       "between N/2 and N base samples and their interval half-widths at N are at "
                                       "most the tolerance", "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "not_converged converged"})
        data["N"] = (("quantity",), used, {"units": "1", "long_name": "base samples of S1 and ST (whole blocks of "
                                                                      "G + 2 runs without a failure)"})
        data["N_half"] = (("quantity",), used_half, {"units": "1", "long_name": "base samples of the _half indices"})
    else:
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
        res = {k: np.full((G, Q), np.nan) for k in keys}
        for j in range(Q):
            kept = _kept_blocks(Y[:, j], status, dz.block)
            used[j] = kept.size
            for k, v in _morris(cfg, dz, Y[:, j], kept).items():
                res[k][:, j] = v
            sel = Y[_rows(kept, dz.block), j]
            mean[j], var[j] = (sel.mean(), sel.var()) if sel.size else (np.nan, np.nan)
        units = "quantity units per unit range of the input (attribute quantity_units)"
        data["mu"] = (dims, res["mu"], {"units": "1", "long_name": "mean elementary effect (Morris)", "comment": units})
        data["mu_star"] = (dims, res["mu_star"], {"units": "1", "long_name": "mean absolute elementary effect (Morris)",
                                                  "comment": units, "ancillary_variables": "mu_star_conf"})
        data["mu_star_conf"] = (dims, res["mu_star_conf"], {"units": "1", "long_name": f"half-width of the {conf} "
                                                            "bootstrap confidence interval of mu_star", "comment": units})
        data["sigma"] = (dims, res["sigma"], {"units": "1", "long_name": "standard deviation of the elementary "
                                              "effects (interactions, non-linearity)", "comment": units})
        data["N"] = (("quantity",), used, {"units": "1", "long_name": "trajectories used (without a failure)"})
    qunits = [QUANTITY_META[n][0] for n in names]
    data["mean"] = (("quantity",), mean, {"units": "1", "long_name": "mean of the quantity over the design's "
                                          "independent runs (A and B; Morris: all)", "comment": "units: quantity_units"})
    data["variance"] = (("quantity",), var, {"units": "1", "long_name": "variance of the quantity over the same runs",
                                             "comment": "units: quantity_units squared"})
    data["n_runs"] = ((), n_runs, {"units": "1", "long_name": "runs of the design"})
    data["n_failed"] = ((), n_failed, {"units": "1", "long_name": "runs that failed (status != 0)"})
    data["samples"] = (("run", "parameter"), dz.X, {"units": "1", "long_name": "the design matrix (SALib)"})
    data["values"] = (("run", "quantity"), Y, {"units": "1", "long_name": "the quantities of every run (NaN: failed)"})
    data["status"] = (("run",), status.astype(np.int32), {"units": "1", "long_name": "solver status of every run"})
    coords = _design_coords(cfg, dz, np.arange(n_runs))
    coords["input"] = ("input", np.array(dz.groups, dtype=object), {"long_name": "input (or group) of the indices"})
    groups = dz.problem.get("groups", dz.names)
    coords["group"] = ("parameter", np.array(groups, dtype=object), {"long_name": "the input (index) each SALib "
                                                                                  "variable belongs to"})
    spec = dict(s.inputs)
    coords["distribution"] = ("parameter", np.array([
        "uniform on [0, 1): seeds the bed's standard normals" if p == MICROSTRUCTURE else _describe(spec[p])
        for p in dz.names], dtype=object), {"long_name": "distribution of the variable (SI units)"})
    out = xr.Dataset(data, coords=coords, attrs=global_attrs(cfg, f"hotspots sensitivity indices ({s.method})"))
    out.attrs.update({
        "method": s.method, "model": s.model, "confidence": s.confidence,
        "design": (f"Saltelli design on a scrambled Sobol' sequence (SALib.sample.sobol, no second order), N = {s.N} "
                   f"base samples of G + 2 = {dz.block} runs" if s.method == "sobol" else
                   f"Morris trajectories (SALib.sample.morris), N = {s.N} trajectories of G + 1 = {dz.block} runs on "
                   f"{s.levels} levels"),
        "estimator": ("SALib.analyze.sobol: Saltelli et al. 2010 first-order and total estimators, bootstrap "
                      f"intervals ({s.resamples} resamples, {conf})" if s.method == "sobol" else
                      f"SALib.analyze.morris: mu, mu_star, sigma, bootstrap interval of mu_star ({s.resamples} "
                      f"resamples, {conf})"),
        "microstructure": ("one input: the standard normals behind the porosity field (porosity_from_normals), a "
                           "fresh bed per matrix row, seeded by the SALib variable 'microstructure' and the block"
                           if s.microstructure else "none: every run has the mean bed"),
        "quantity_units": " ".join(qunits),
        "residence_T_ig": residence_threshold(cfg, run_spec(cfg)) if s.model == "solver" else "none",
        "failures": "a run that failed or gave a non-finite quantity drops its whole block from that quantity",
    })
    return out


def _describe(spec) -> str:
    if spec.distribution == "normal":
        return f"normal, mean {spec.mean:g}, sd {spec.sd:g}"
    if spec.distribution == "truncated_normal":
        return f"truncated normal, mean {spec.mean:g}, sd {spec.sd:g}, on [{spec.bounds[0]:g}, {spec.bounds[1]:g}]"
    return f"{spec.distribution.replace('_', '-')} on [{spec.bounds[0]:g}, {spec.bounds[1]:g}]"


# --------------------------------------------------------------------------------------------------
# Figure and cost
# --------------------------------------------------------------------------------------------------


def plot_sensitivity(product, output) -> None:
    """Bar chart of the indices per quantity with their intervals (Sobol': S1 and ST; Morris: mu*)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..figures.footer import draw_footer, footer_text

    ds = xr.open_dataset(product).load() if not isinstance(product, xr.Dataset) else product
    names = [str(q) for q in ds.quantity.values]
    inputs = [str(i) for i in ds.input.values]
    sobol = ds.attrs["method"] == "sobol"
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names) + 1.0, 3.8), squeeze=False)
    x = np.arange(len(inputs))
    units = ds.attrs.get("quantity_units", "").split()
    for j, (ax, q) in enumerate(zip(axes[0], names)):
        if sobol:
            for k, (key, off) in enumerate((("S1", -0.2), ("ST", 0.2))):
                ax.bar(x + off, ds[key].values[:, j], 0.4, yerr=ds[f"{key}_conf"].values[:, j], capsize=3,
                       label=key, color=("tab:blue", "tab:orange")[k])
            ends = np.r_[ds.S1.values[:, j] - ds.S1_conf.values[:, j], ds.ST.values[:, j] + ds.ST_conf.values[:, j]]
            lo, hi = np.nanmin(ends, initial=0.0), np.nanmax(ends, initial=1.0)
            ax.set_ylim(max(-0.5, min(-0.1, lo)), min(1.5, max(1.1, hi)))  # intervals beyond are cut at the frame
            if lo < -0.5 or hi > 1.5:
                ax.text(0.02, 0.97, "intervals cut at the frame", transform=ax.transAxes, fontsize=6, va="top")
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(f"{q} (N = {int(ds.N.values[j])})", fontsize=9)
        else:
            ax.bar(x, ds.mu_star.values[:, j], 0.6, yerr=ds.mu_star_conf.values[:, j], capsize=3, label="mu*")
            ax.plot(x, ds.sigma.values[:, j], "kd", ms=4, label="sigma")
            ax.set_title(f"{q} ({units[j] if j < len(units) else ''} per unit range)", fontsize=9)
        ax.set_xticks(x)
        ax.set_xticklabels(inputs, rotation=35, ha="right", fontsize=7)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    conf = f"{float(ds.attrs.get('confidence', 0.95)):.0%}"
    what = f"Sobol' indices, {conf} intervals" if sobol else f"Morris screening, {conf} intervals of mu*"
    title = (f"{what}; study {ds.attrs.get('study')}, preset {ds.attrs.get('preset')}, flow {ds.attrs.get('flow')}, "
             f"model {ds.attrs.get('model')}")
    fig.suptitle("\n".join(textwrap.wrap(title, 40 + 45 * len(names))), fontsize=8)
    draw_footer(fig, footer_text(ds.attrs))
    fig.savefig(output, dpi=120)
    plt.close(fig)


def estimate_cost(cfg) -> tuple[int, int, float]:
    """(runs, solver batches, CPU seconds) of the study's solver runs: one batch per distinct run config, each
    padded to whole vectors of VECTOR_LANES realizations, at the grind time of pipeline.perf.cost."""
    s = cfg.sensitivity
    problem = _problem(cfg)
    G = len(dict.fromkeys(problem.get("groups", problem["names"])))
    block = G + 2 if s.method == "sobol" else G + 1
    runs = s.N * block
    if s.model != "solver":
        return runs, 0, 0.0
    from solver.state import VECTOR_LANES

    from ..perf.cost import grind_ns, steps_per_realization

    batches = s.N * (block - (1 if s.microstructure else 0))
    g, _ = grind_ns(cfg.model.flow, cfg.hotspot.model == "shell")
    cpu = batches * VECTOR_LANES * g * 1e-9 * cfg.grid.cells * steps_per_realization(cfg)
    return runs, batches, cpu
