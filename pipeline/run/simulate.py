"""Runs: one deterministic case or one Monte Carlo chunk, from a Config to a labelled xarray Dataset
(design.md 5).  The config -> solver mapping is in :mod:`pipeline.run.parameters`, the NetCDF schema and the
writer in :mod:`pipeline.run.netcdf`, the points where tests inject faults in :mod:`pipeline.run.checkpoints`.
"""
from __future__ import annotations

import time as _time
from typing import TYPE_CHECKING

import numpy as np

from solver import state as S
from solver.integrate import integrate

from .checkpoints import reach
from ..errors import NumericalFailure
from .fields import realization_rng, sample_bed, sample_porosity
from .netcdf import ALWAYS_SAVED, coordinates, global_attrs, run_variables, saved_fields
from .parameters import FIELD_CODE, cell_centres, initial_state, output_times, solver_params
from .timing import phase

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["NumericalFailure", "run_batch", "deterministic_dataset", "sample_fields", "check_chunk_arguments",
           "chunk_variables", "chunk_dataset"]


def run_batch(cfg, alpha_s, threads=1, labels=None, fields=None):
    """Integrate the realizations of ``alpha_s`` (nx, R) (None: the mean bed) to t_end; the solver's raw
    result dict plus ``wall_time``.  ``labels`` name the lanes for the tests' fault injection
    (:mod:`pipeline.run.checkpoints`); ``fields``: the names of the saved fields, in the order of the
    result's ``frames`` (default: :func:`pipeline.run.netcdf.saved_fields`)."""
    with phase("initial state"):
        prm = solver_params(cfg)
        U = initial_state(cfg, prm, alpha_s)
        reach("initial_state", U=U, labels=labels, cells=cfg.grid.cells)
        field_ids = [FIELD_CODE[f] for f in (saved_fields(cfg) if fields is None else fields)]
    with phase("solve (integrate: steps, frames, accumulators)"):
        t0 = _time.perf_counter()
        out = integrate(U, output_times(cfg), prm, field_ids, np.asarray(cfg.analysis.T_ig, float),
                        threads=threads)
        out["wall_time"] = _time.perf_counter() - t0
    return out


def deterministic_dataset(cfg, alpha_s=None, title="hotspots simulation", extra_attrs=None, threads=1):
    """One run with dims (x, t); ``alpha_s`` (nx,) optional initial field.  Raises NumericalFailure."""
    import xarray as xr

    a = None if alpha_s is None else np.asarray(alpha_s, float)[:, None]
    out = run_batch(cfg, a, threads, ["deterministic"])
    if out["status"][0] != 0:
        code = int(out["status"][0])
        raise NumericalFailure(f"{S.STATUS_REASONS[code]} at cell {int(out['fail_cell'][0])}, "
                               f"t = {out['fail_time'][0]:.6e} s (status {code})")
    coords = coordinates(cell_centres(cfg), output_times(cfg), np.asarray(cfg.analysis.T_ig, float))
    ds = xr.Dataset(run_variables(cfg, out), coords=coords, attrs=global_attrs(cfg, title)).isel(realization=0)
    ds = ds.transpose("x", "t", "T_ig", ...)
    ds.attrs["wall_time_s"] = out["wall_time"]
    ds.attrs.update(extra_attrs or {})
    return ds


def sample_fields(cfg, sigma_index: int, realizations) -> tuple[np.ndarray, np.ndarray]:
    """Initial alpha_s (nx, R) and rejection counts (design.md 6): a physical bed (porosity.field.grain_size)
    seeded by (seed, sigma value, realization) and averaged over the grid's cells; a per-cell field seeded
    by (seed, sigma_index, realization)."""
    por = cfg.porosity
    nx = cfg.grid.cells
    fields = np.empty((nx, len(realizations)))
    rejections = np.zeros(len(realizations), dtype=np.int64)
    if por.field.grain_size is not None:
        for k, r in enumerate(realizations):
            bed = sample_bed(por, cfg.monte_carlo.seed, por.sigma[sigma_index], int(r), cfg.grid.length)
            fields[:, k], rejections[k] = bed.cell_averages(nx), bed.rejections
        return fields, rejections
    for k, r in enumerate(realizations):
        rng = realization_rng(cfg.monte_carlo.seed, sigma_index, int(r))
        fields[:, k], rejections[k] = sample_porosity(
            rng, nx, cfg.dx, por.mean, por.sigma[sigma_index], por.field.type, por.field.correlation_length,
            tuple(por.bounds))
    return fields, rejections


def check_chunk_arguments(cfg, sigma_index: int, chunk: int) -> None:
    """ValueError (one line naming the argument) unless (sigma_index, chunk) exists in the study."""
    if cfg.porosity is None:
        raise ValueError("porosity: a Monte Carlo chunk needs a porosity block (got null)")
    if not 0 <= sigma_index < len(cfg.porosity.sigma):
        raise ValueError(f"--sigma-index: expected 0..{len(cfg.porosity.sigma) - 1}, got {sigma_index}")
    if not 0 <= chunk < cfg.n_chunks():
        raise ValueError(f"--chunk: expected 0..{cfg.n_chunks() - 1}, got {chunk}")


def chunk_variables(cfg, sigma_index: int, chunk: int, threads=1) -> tuple[dict, dict, dict]:
    """One Monte Carlo chunk, realizations advanced together: (data variables, coordinates, attributes) of
    its dims (realization, x, t) Dataset, as (dims, values, attrs) tuples (netcdf.write_variables writes
    them without xarray)."""
    check_chunk_arguments(cfg, sigma_index, chunk)
    real = np.asarray(cfg.chunk_realizations(chunk))
    with phase("field sampling"):
        alpha0, rejections = sample_fields(cfg, sigma_index, real)
    out = run_batch(cfg, alpha0, threads, [f"{sigma_index}:{r}" for r in real])
    with phase("labelling"):
        data = run_variables(cfg, out)
        # the energy audit's per-frame totals stay; its fields (float64, several per cell and frame) are saved by
        # deterministic runs only: a chunk writes the fields of output.fields and the tracer
        for name in set(saved_fields(cfg)) - set(cfg.output.fields) - set(ALWAYS_SAVED):
            del data[name]
        data["alpha_s_initial"] = (("realization", "x"), alpha0.T, {"units": "1", "long_name": "initial solid volume fraction"})
        data["rejections"] = (("realization",), rejections, {"units": "1", "long_name": "resampled out-of-bounds draws"})
        coords = coordinates(cell_centres(cfg), output_times(cfg), np.asarray(cfg.analysis.T_ig, float))
        coords["realization"] = ("realization", real, {"standard_name": "realization", "long_name": "realization index within its sigma", "units": "1"})
        coords["sigma"] = ((), cfg.porosity.sigma[sigma_index], {"units": "1", "long_name": "standard deviation of the initial alpha_s"})
        coords["sigma_index"] = ((), sigma_index, {"units": "1", "long_name": "index of sigma in porosity.sigma"})
        attrs = global_attrs(cfg, f"hotspots chunk {chunk} of sigma index {sigma_index}")
        attrs["chunk"] = chunk
        attrs["wall_time_s"] = out["wall_time"]
    return data, coords, attrs


def chunk_dataset(cfg, sigma_index: int, chunk: int, threads=1) -> xr.Dataset:
    """One Monte Carlo chunk as an xarray Dataset, dims (realization, x, t) (:func:`chunk_variables`)."""
    import xarray as xr

    data, coords, attrs = chunk_variables(cfg, sigma_index, chunk, threads)
    return xr.Dataset(data, coords=coords, attrs=attrs)
