"""One pass over the saved frames of the realizations of one sigma, a block of realizations at a time
(``hotspots reduce``, physics.md 6.4): the ensemble sums and counts of the frame statistics, and the frames
that the probe and the example profiles need.

The frames, (realization, x, t) per field, are the only inputs of a reduction that grow with the number of
realizations times the grid; they are read ``BLOCK_REALIZATIONS`` realizations at a time (whatever the chunk
files are), one chunk file open at a time (without HDF5 chunk cache, pipeline.products.reduce), so the memory of the
pass does not grow with the ensemble.  The per-realization accumulators and
diagnostics, (realization, x[, T_ig]), are gathered whole by the caller: the pooled KDEs, quantiles and
bootstraps need every value.

**Bits.**  Every sum adds the realizations one at a time in realization order, ``((f_0 + f_1) + f_2) + ...``,
which is what a NumPy sum over the leading axis of the whole (realization, x, t) array does, so the sums do not
depend on the block size, on the chunk files or on the order of the files, and equal the whole-array
reduction of earlier versions bit for bit (``tests/test_reduce.py``).  Values are promoted to float64 before
they are added.
"""
from __future__ import annotations

from dataclasses import dataclass

import dask
import numpy as np
import xarray as xr

from solver.state import BED_FRACTION

#: the saved fields the frame statistics read, which every product needs (pipeline.products.reduce checks them)
FRAME_FIELDS = ("alpha_s", "T_ps", "rate", "inflow_fraction")
#: realizations read and added per block: 64 paper realizations of 4 fields are about 35 MB in float32 on
#: disk and 70 MB per float64 copy
BLOCK_REALIZATIONS = 64


@dataclass
class FrameStatistics:
    """Ensemble sums and counts over the realizations that did not fail, and the frames at the probe time.

    Maps (x, t): ``n_bed`` (realizations holding bed material), ``T_ps_sum`` and ``rate_sum`` (over bed
    material, NaN counted as 0), ``alpha_s_mean`` and ``inflow_fraction_mean`` (every realization, NaN kept);
    ``n_above`` (T_ig, x, t): realizations with bed material and T_ps > T_ig.  At the probe frame ``k_h``,
    (realization, x): ``T_ps_h``, ``alpha_s_h``, ``inflow_fraction_h``; ``example``: the (x, t) fields of
    the first realization (None without realizations).
    """

    n: int
    n_bed: np.ndarray
    T_ps_sum: np.ndarray
    rate_sum: np.ndarray
    alpha_s_mean: np.ndarray
    inflow_fraction_mean: np.ndarray
    n_above: np.ndarray
    T_ps_h: np.ndarray
    alpha_s_h: np.ndarray
    inflow_fraction_h: np.ndarray
    example: dict | None


def add_in_order(total, rows):
    """``total + rows[0] + rows[1] + ...`` added one row at a time (``total`` None: start from rows[0])."""
    start = 0
    if total is None:
        total, start = np.array(rows[0], copy=True), 1
    for row in rows[start:]:
        total += row
    return total


def _as_float64(b: xr.Dataset) -> dict:
    b = b.transpose("realization", "x", "t")
    return {v: np.asarray(b[v].values, dtype=np.float64) for v in FRAME_FIELDS}


def file_realizations(files) -> list:
    """``[(path, realizations)]`` of the chunk files, in the order of their first realization."""
    out = []
    for f in files:
        with xr.open_dataset(f, engine="netcdf4", cache=False) as d:
            r = np.asarray(d["realization"].values) if "realization" in d.variables else np.array([], dtype=np.int64)
        out.append((str(f), r))
    return sorted(out, key=lambda fr: (fr[1].min() if fr[1].size else np.inf, fr[0]))


def in_realization_order(file_reals) -> bool:
    """True if the files, in this order, hold strictly increasing realizations (chunk files do)."""
    r = np.concatenate([fr[1] for fr in file_reals]) if file_reals else np.array([])
    return bool(r.size < 2 or (np.diff(r) > 0).all())


def file_blocks(file_reals, wanted, block: int | None = None):
    """The frame fields of the realizations ``wanted`` (sorted) as float64 (realization, x, t) NumPy arrays,
    ``block`` realizations at a time, from the chunk files ``file_reals`` (:func:`file_realizations`, in
    realization order) opened one at a time."""
    block = block or BLOCK_REALIZATIONS
    wanted = np.asarray(wanted)
    for path, reals in file_reals:
        local = np.where(np.isin(reals, wanted))[0]
        if not local.size:
            continue
        with xr.open_dataset(path, engine="netcdf4", cache=False) as d:
            for start in range(0, local.size, block):
                part = local[start:start + block]
                contiguous = part[-1] - part[0] + 1 == part.size
                sel = slice(int(part[0]), int(part[-1]) + 1) if contiguous else part
                yield _as_float64(d[list(FRAME_FIELDS)].isel(realization=sel).load())


def dataset_blocks(ds: xr.Dataset, index, block: int | None = None):
    """The frame fields of the realizations at positions ``index`` of ``ds``, as float64 (realization, x, t)
    NumPy arrays, ``block`` realizations at a time, in the order of ``index`` (a dataset in memory, or files
    that :func:`file_blocks` cannot read in realization order)."""
    block = block or BLOCK_REALIZATIONS
    index = np.asarray(index, dtype=np.int64)
    for start in range(0, index.size, block):
        part = index[start:start + block]
        with dask.config.set(scheduler="synchronous"):  # HDF5 is not thread-safe
            yield _as_float64(ds[list(FRAME_FIELDS)].isel(realization=part).compute())


def frame_statistics(blocks, T_ig, k_h: int, nx: int, nt: int) -> FrameStatistics:
    """The frame statistics in one pass over ``blocks`` (:func:`file_blocks` or :func:`dataset_blocks`, in
    realization order) on ``nx`` cells and ``nt`` frames."""
    T_ig = np.asarray(T_ig, dtype=np.float64)
    n_bed = np.zeros((nx, nt), dtype=np.int64)
    n_above = np.zeros((T_ig.size, nx, nt), dtype=np.int64)
    sums = dict.fromkeys(("T_ps", "rate", "alpha_s", "inflow_fraction"))
    at_h = {v: [] for v in ("T_ps", "alpha_s", "inflow_fraction")}
    example = None
    n = 0
    for f in blocks:
        n += f["T_ps"].shape[0]
        bed = f["inflow_fraction"] < BED_FRACTION
        n_bed += bed.sum(axis=0)
        n_above += ((f["T_ps"][:, None] > T_ig[None, :, None, None]) & bed[:, None]).sum(axis=0)
        for v in ("T_ps", "rate"):  # over bed material; a NaN adds nothing, as in a NaN-skipping sum
            masked = np.where(bed, f[v], 0.0)
            sums[v] = add_in_order(sums[v], np.where(np.isnan(masked), 0.0, masked))
        for v in ("alpha_s", "inflow_fraction"):  # every realization, NaN kept
            sums[v] = add_in_order(sums[v], f[v])
        for v in at_h:
            at_h[v].append(f[v][:, :, k_h].copy())  # a copy: a view would keep the whole block alive
        if example is None:
            example = {v: f[v][0].copy() for v in ("alpha_s", "T_ps", "inflow_fraction")}
    empty = np.full((nx, nt), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = {v: sums[v] / np.float64(n) if n else empty for v in ("alpha_s", "inflow_fraction")}
    h = {v: np.concatenate(at_h[v]) if at_h[v] else np.zeros((0, nx)) for v in at_h}
    return FrameStatistics(n, n_bed, sums["T_ps"] if n else np.zeros((nx, nt)), sums["rate"] if n else np.zeros((nx, nt)),
                           mean["alpha_s"], mean["inflow_fraction"], n_above, h["T_ps"], h["alpha_s"],
                           h["inflow_fraction"], example)
