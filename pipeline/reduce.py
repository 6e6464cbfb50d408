"""Per-sigma products (``hotspots reduce``) and the across-sigma summary (``hotspots summarize``).

Reductions run with Dask-xarray over the chunk files of one sigma (design.md 6), under the synchronous
scheduler because HDF5 is not thread-safe.  Estimators are those of physics.md 6.4 and 11:

- ensemble means <T_ps>_s(x, t), <Rdot>_s(x, t) and the exceedance fraction P[T_ps > T_ig](x, t) with
  Wilson 95 % intervals, over the realizations that did not fail;
- the probe (x_h, t_h): t_h = analysis.probe.t (the saved frame at or just below it), x_h on the
  ensemble-mean front at t_h (``x: auto``) or the configured x; at the probe the empirical exceedance with
  its Wilson interval, the KDE PDF and CDF of T_ps (Gaussian kernel, MATLAB ksdensity bandwidth
  h = MAD/0.6745 (4/(3N))^(1/5), see pipeline.stats), the same at +-2 cells, and the front-following probe
  (each realization's peak T_ps within +-2 cells of its own front at t_h);
- pooled space-time exceedance (time-weighted: sum of dt with T_ps > T_ig over every step, from the exact
  accumulators), residence time (total and longest contiguous time above) as reflected KDEs, and the
  share of (cell, realization) pairs with any time above; the first two cells beside the piston are
  dropped, as in the authors' Fig. 5;
- failures: failed realizations are excluded and counted; above monte_carlo.max_failed_fraction the
  reduction fails (exit code 3).
"""
from __future__ import annotations

import sys

import dask
import numpy as np
import xarray as xr

from . import stats
from .simulate import _attrs, energy_budget, write_netcdf

DROP_CELLS = 2  # cells beside the piston left out of pooled statistics (the piston start-up layer)
PROBE_OFFSETS = np.arange(-2, 3)
QUANTILES = np.array([0.5, 0.9, 0.99])
REQUIRED_FIELDS = ("alpha_s", "T_ps", "rate")
REQUIRED_VARS = ("status", "time_above", "longest_above", "T_ps_max", "E_hs_max", "alpha_s_initial", "rejections",
                 "sigma")
EXIT_NUMERICAL = 3


class ReductionError(ValueError):
    """Inputs that cannot be reduced (wrong files, missing fields): exit code 2 at the CLI."""


def open_chunks(files) -> xr.Dataset:
    """Open the chunk files of one sigma as one lazy (Dask) dataset along ``realization``.

    One Dask chunk per file: the files are chunked on disk by single realizations, and Dask chunks that
    small (600 per variable) made the reduction twice as slow through task overhead alone (measured).
    """
    ds = xr.open_mfdataset(sorted(str(f) for f in files), combine="nested", concat_dim="realization",
                           data_vars="minimal", coords="minimal", compat="override", engine="netcdf4",
                           parallel=False, chunks={"realization": -1})
    return ds.sortby("realization")


def front_cell(alpha, level, start=DROP_CELLS):
    """Index of the first cell (from the piston) whose alpha_s falls below ``level``: the compaction front.

    Scanning from the compacted side is robust to random cells ahead of the front that exceed the level.
    Returns -1 when the profile never falls below the level.
    """
    below = np.where(alpha[start:] < level)[0]
    return int(below[0] + start) if below.size else -1


def front_position(alpha, x, level, start=DROP_CELLS):
    """Interpolated position where alpha_s first falls below ``level`` (from the piston); NaN if it never does."""
    i = front_cell(alpha, level, start)
    if i <= 0:
        return np.nan
    f = (alpha[i - 1] - level) / (alpha[i - 1] - alpha[i])
    return x[i - 1] + f * (x[i] - x[i - 1])


def front_levels(mean_alpha_th, alpha_init):
    """Compacted alpha_s (the maximum of the ensemble mean at t_h) and the front level halfway to it."""
    compacted = float(np.nanmax(mean_alpha_th[DROP_CELLS:]))
    return compacted, 0.5 * (alpha_init + compacted)


def _kde_block(samples, prefix, grid_dim, T_ig):
    """Exceedance (empirical + Wilson, and from the KDE) and KDE PDF/CDF of one probe's samples."""
    x = np.asarray(samples, float)
    x = x[np.isfinite(x)]
    n = x.size
    label = {"probe": "fixed-point probe", "front": "front-following probe"}[prefix]
    k = np.array([(x > T).sum() for T in T_ig])
    lo, hi = stats.wilson_interval(k, np.full_like(k, n))
    grid = stats.kde_grid(x, 100)
    h = stats.ksdensity_bandwidth(x) if n else np.nan
    pdf, cdf = stats.kde_pdf_cdf(x, grid, h) if n else (np.full(100, np.nan),) * 2
    if n and h > 0:
        _, cdf_T = stats.kde_pdf_cdf(x, np.asarray(T_ig, float), h)
    else:
        cdf_T = np.full(len(T_ig), np.nan)
    return {
        f"{prefix}_exceedance": (("T_ig",), k / n if n else np.full(len(T_ig), np.nan), {"units": "1", "long_name": f"{label}: fraction of realizations with T_ps > T_ig"}),
        f"{prefix}_exceedance_lo": (("T_ig",), lo, {"units": "1", "long_name": "Wilson 95 % interval, lower"}),
        f"{prefix}_exceedance_hi": (("T_ig",), hi, {"units": "1", "long_name": "Wilson 95 % interval, upper"}),
        f"{prefix}_kde_exceedance": (("T_ig",), 1.0 - cdf_T, {"units": "1", "long_name": f"{label}: 1 - F_KDE(T_ig)"}),
        f"{prefix}_T_grid": ((grid_dim,), grid, {"units": "K", "long_name": f"{label}: KDE evaluation points"}),
        f"{prefix}_pdf": ((grid_dim,), pdf, {"units": "K-1", "long_name": f"{label}: KDE density of T_ps"}),
        f"{prefix}_cdf": ((grid_dim,), cdf, {"units": "1", "long_name": f"{label}: KDE CDF of T_ps"}),
        f"{prefix}_bandwidth": ((), h, {"units": "K", "long_name": "KDE bandwidth (MATLAB ksdensity rule)"}),
        f"{prefix}_n": ((), n, {"units": "1", "long_name": "number of samples"}),
    }


def _residence_block(values, name, T_ig):
    """Reflected KDE PDF/CDF, quantiles and count of the positive residence times, per threshold."""
    pdf = np.full((len(T_ig), 100), np.nan)
    cdf = np.full_like(pdf, np.nan)
    grid = np.full_like(pdf, np.nan)
    quant = np.full((len(T_ig), QUANTILES.size), np.nan)
    count = np.zeros(len(T_ig), dtype=np.int64)
    for j in range(len(T_ig)):
        v = values[..., j].ravel()
        v = v[v > 0]
        count[j] = v.size
        if v.size:
            grid[j] = stats.kde_grid(v, 100, positive=True)
            pdf[j], cdf[j] = stats.reflected_kde_pdf_cdf(v, grid[j])
            quant[j] = np.quantile(v, QUANTILES)
    what = "total" if name == "time_above" else "longest contiguous"
    return {
        f"{name}_grid": (("T_ig", "tau_point"), grid, {"units": "s", "long_name": f"{what} time above T_ig: KDE points"}),
        f"{name}_pdf": (("T_ig", "tau_point"), pdf, {"units": "s-1", "long_name": f"{what} time above T_ig (> 0): reflected KDE density"}),
        f"{name}_cdf": (("T_ig", "tau_point"), cdf, {"units": "1", "long_name": f"{what} time above T_ig (> 0): reflected KDE CDF"}),
        f"{name}_quantile": (("T_ig", "quantile"), quant, {"units": "s", "long_name": f"quantiles of the {what} time above T_ig (> 0)"}),
        f"{name}_n": (("T_ig",), count, {"units": "1", "long_name": f"number of (cell, realization) pairs with {what} time above > 0"}),
    }


def _mean_interval(per_realization, name, units, long_name):
    """Mean over realizations with a percentile-bootstrap 95 % interval; a second axis is T_ig."""
    v = np.asarray(per_realization, float)
    cols = v[:, None] if v.ndim == 1 else v
    est = np.array([c.mean() if c.size else np.nan for c in cols.T])
    lo, hi = np.array([stats.bootstrap_mean_interval(c) for c in cols.T]).T
    dims = () if v.ndim == 1 else ("T_ig",)
    shape = (lambda a: a[0]) if v.ndim == 1 else (lambda a: a)
    return {
        name: (dims, shape(est), {"units": units, "long_name": long_name}),
        f"{name}_lo": (dims, shape(lo), {"units": units, "long_name": "bootstrap 95 % interval over realizations, lower"}),
        f"{name}_hi": (dims, shape(hi), {"units": units, "long_name": "bootstrap 95 % interval over realizations, upper"}),
    }


def reduce_dataset(cfg, ds: xr.Dataset, sigma_index: int) -> xr.Dataset:
    """All per-sigma products from a (lazy) chunk dataset of one sigma."""
    missing = [f for f in REQUIRED_FIELDS if f not in ds]
    if missing:
        raise ReductionError(f"output.fields: the products need {', '.join(REQUIRED_FIELDS)}; "
                             f"the chunk files lack {', '.join(missing)}")
    missing = [v for v in REQUIRED_VARS if v not in ds.variables]
    if missing:
        raise ReductionError(f"these are not hotspots chunk files: {', '.join(missing)} missing")
    sig = cfg.porosity.sigma[sigma_index]
    if not np.isclose(float(ds.sigma), sig):
        raise ReductionError(f"chunk files hold sigma = {float(ds.sigma):g}, config sigma[{sigma_index}] = {sig:g}")
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    if not np.allclose(ds.T_ig.values, T_ig):
        raise ReductionError("analysis.T_ig: chunk files were run with other thresholds; rerun the chunks")
    status = ds.status.values
    n_total = status.size
    expected = cfg.monte_carlo.realizations
    if n_total != expected or not np.array_equal(np.sort(ds.realization.values), np.arange(expected)):
        raise ReductionError(f"chunk files hold {n_total} realizations, expected 0..{expected - 1} exactly once")
    ok_idx = np.where(status == 0)[0]
    n_ok = ok_idx.size
    n_failed = n_total - n_ok
    # one Dask chunk along realization, in float64: the sums then run in realization order whatever the
    # chunk files were, so the products' bits do not depend on monte_carlo.chunk_size
    d = ds.isel(realization=ok_idx)
    d = d.assign({v: d[v].astype("float64") for v in d.data_vars if d[v].dtype.kind == "f"}).chunk({"realization": -1})
    Tda = xr.DataArray(T_ig, dims="T_ig", coords={"T_ig": ds.T_ig})
    with dask.config.set(scheduler="synchronous"):
        # skipna=False: the realizations left are finite by their status (the solver's guards), so the
        # NaN-skipping means (a copy of every array) are not needed; a NaN would show, not vanish
        mean_T, mean_rate, mean_alpha, n_above, T_st, rate_st, ta, la, tmax, ehs, a0 = dask.compute(
            d.T_ps.mean("realization", skipna=False).transpose("x", "t"),
            d.rate.mean("realization", skipna=False).transpose("x", "t"),
            d.alpha_s.mean("realization", skipna=False).transpose("x", "t"),
            (d.T_ps > Tda).sum("realization").transpose("T_ig", "x", "t"),
            d.T_ps.isel(x=slice(DROP_CELLS, None)).mean(("x", "t"), skipna=False),
            d.rate.isel(x=slice(DROP_CELLS, None)).mean(("x", "t"), skipna=False),
            d.time_above.transpose("realization", "x", "T_ig"), d.longest_above.transpose("realization", "x", "T_ig"),
            d.T_ps_max.transpose("realization", "x"), d.E_hs_max, d.alpha_s_initial)
    t = ds.t.values
    x = ds.x.values
    nx = x.size
    lo, hi = stats.wilson_interval(n_above.values, np.full(n_above.shape, n_ok))
    data = {
        "mean_T_ps": (("x", "t"), mean_T.values, {"units": "K", "long_name": "<T_ps>_s, ensemble mean of the pore-surface temperature"}),
        "mean_rate": (("x", "t"), mean_rate.values, {"units": "s-1", "long_name": "<Rdot>_s, ensemble mean of the reaction rate"}),
        "mean_alpha_s": (("x", "t"), mean_alpha.values, {"units": "1", "long_name": "<alpha_s>_s"}),
        "exceedance": (("T_ig", "x", "t"), n_above.values / max(n_ok, 1), {"units": "1", "long_name": "P[T_ps > T_ig](x, t), fraction of realizations"}),
        "exceedance_lo": (("T_ig", "x", "t"), lo, {"units": "1", "long_name": "Wilson 95 % interval, lower"}),
        "exceedance_hi": (("T_ig", "x", "t"), hi, {"units": "1", "long_name": "Wilson 95 % interval, upper"}),
    }
    # probe time: the saved frame at or just below analysis.probe.t
    k_h = int(np.searchsorted(t, cfg.analysis.probe.t * (1 + 1e-9), side="right") - 1)
    a_comp, level = front_levels(mean_alpha.values[:, k_h], cfg.porosity.mean)
    x_front = front_position(mean_alpha.values[:, k_h], x, level)
    if cfg.analysis.probe.x == "auto":
        if not np.isfinite(x_front):
            raise ReductionError("analysis.probe: no compaction front in the ensemble mean at t_h; choose probe.x")
        i_h = int(np.argmin(np.abs(x - x_front)))  # the cell centre nearest to the mean front
    else:
        i_h = int(np.argmin(np.abs(x - float(cfg.analysis.probe.x))))
    T_h = d.T_ps.isel(t=k_h).transpose("realization", "x").values  # one frame, in memory
    a_h = d.alpha_s.isel(t=k_h).transpose("realization", "x").values
    data.update(_kde_block(T_h[:, i_h], "probe", "T_point", T_ig))
    data["probe_samples"] = (("realization_ok",), T_h[:, i_h], {"units": "K", "long_name": "T_ps(x_h, t_h) per realization that did not fail, in realization order"})
    off = np.clip(i_h + PROBE_OFFSETS, 0, nx - 1)
    k_off = np.array([[(T_h[:, i] > T).sum() for T in T_ig] for i in off])
    lo_o, hi_o = stats.wilson_interval(k_off, np.full_like(k_off, n_ok))
    data["probe_offset_exceedance"] = (("offset", "T_ig"), k_off / max(n_ok, 1), {"units": "1", "long_name": "fraction above T_ig at x_h + offset cells"})
    data["probe_offset_exceedance_lo"] = (("offset", "T_ig"), lo_o, {"units": "1", "long_name": "Wilson 95 % interval, lower"})
    data["probe_offset_exceedance_hi"] = (("offset", "T_ig"), hi_o, {"units": "1", "long_name": "Wilson 95 % interval, upper"})
    if cfg.analysis.probe.follow_front:
        own = np.array([front_cell(a_h[r], level) for r in range(n_ok)], dtype=np.int64)
        peak = np.full(n_ok, np.nan)
        for r in range(n_ok):
            if own[r] >= 0:
                peak[r] = T_h[r, max(own[r] - 2, 0):own[r] + 3].max()
        data.update(_kde_block(peak, "front", "T_point", T_ig))
        data["front_samples"] = (("realization_ok",), peak, {"units": "K", "long_name": "peak T_ps within +-2 cells of each realization's own front at t_h"})
        data["front_cell"] = (("realization_ok",), own, {"units": "1", "long_name": "each realization's front cell at t_h (-1: none)"})
    # pooled, time-weighted space-time statistics from the exact accumulators (cells beside the piston dropped)
    t_end = cfg.time.t_end
    ta_v = ta.values[:, DROP_CELLS:, :]  # (realization, x, T_ig)
    la_v = la.values[:, DROP_CELLS:, :]
    data.update(_mean_interval(ta_v.sum(axis=1) / ((nx - DROP_CELLS) * t_end), "pooled_exceedance", "1",
                               "pooled space-time fraction of time with T_ps > T_ig (time-weighted, every step)"))
    data.update(_mean_interval((ta_v > 0).mean(axis=1), "fraction_any_above", "1",
                               "fraction of (cell, realization) pairs with any time above T_ig"))
    data.update(_residence_block(ta_v, "time_above", T_ig))
    data.update(_residence_block(la_v, "longest_above", T_ig))
    data.update(_mean_interval(T_st.values, "mean_T_ps_spacetime", "K", "space-time mean of <T_ps>_s"))
    data.update(_mean_interval(rate_st.values, "mean_rate_spacetime", "s-1", "space-time mean of <Rdot>_s"))
    data["T_ps_max_mean"] = (("x",), tmax.values.mean(axis=0), {"units": "K", "long_name": "ensemble mean of the per-step maximum of T_ps"})
    budget = energy_budget(cfg)
    exceeded = ehs.values > budget
    data["energy_budget"] = ((), budget, {"units": "J kg-1", "long_name": "internal energy the shock delivers, u_p^2/2"})
    data["E_hs_max"] = ((), float(ehs.values.max()) if n_ok else np.nan, {"units": "J kg-1", "long_name": "largest hot-spot heat per unit solid mass"})
    data["energy_budget_exceeded"] = ((), np.int8(exceeded.any()), {"units": "1", "long_name": "1 if E_hs exceeded the budget in any realization (model not energy-consistent)"})
    data["energy_budget_exceeded_fraction"] = ((), exceeded.mean() if n_ok else np.nan, {"units": "1", "long_name": "fraction of realizations whose E_hs exceeded the budget"})
    # counts and the heterogeneity measures
    data["n_realizations"] = ((), n_total, {"units": "1", "long_name": "realizations run"})
    data["n_failed"] = ((), n_failed, {"units": "1", "long_name": "realizations excluded because they failed"})
    data["failed_realizations"] = (("failed",), ds.realization.values[status != 0], {"units": "1", "long_name": "indices of failed realizations"})
    data["failed_status"] = (("failed",), status[status != 0], {"units": "1", "long_name": "status codes of failed realizations"})
    data["rejections"] = ((), int(ds.rejections.sum()), {"units": "1", "long_name": "resampled out-of-bounds porosity draws"})
    data["initial_alpha_s_std"] = ((), float(a0.values.std()), {"units": "1", "long_name": "sample standard deviation of alpha_s(x, 0)"})
    data["CV_s"] = ((), sig / cfg.porosity.mean, {"units": "1", "long_name": "sigma / mean(alpha_s) (the paper's figure axis)"})
    data["CV_g"] = ((), sig / (1 - cfg.porosity.mean), {"units": "1", "long_name": "sigma / mean(alpha_g)"})
    data["x_h"] = ((), x[i_h], {"units": "m", "long_name": "probe position"})
    data["x_front_mean"] = ((), x_front, {"units": "m", "long_name": "ensemble-mean front position at t_h (interpolated)"})
    data["t_h"] = ((), t[k_h], {"units": "s", "long_name": "probe time (saved frame at or below analysis.probe.t)"})
    data["alpha_s_compacted"] = ((), a_comp, {"units": "1", "long_name": "compacted alpha_s (max of <alpha_s> at t_h)"})
    if n_ok:
        data["example_alpha_s"] = (("x", "t"), d.alpha_s.isel(realization=0).transpose("x", "t").values, {"units": "1", "long_name": "alpha_s of the first realization that did not fail"})
        data["example_T_ps"] = (("x", "t"), d.T_ps.isel(realization=0).transpose("x", "t").values, {"units": "K", "long_name": "T_ps of the first realization that did not fail"})
    coords = {"x": ("x", x, {"units": "m", "long_name": "cell centre"}),
              "t": ("t", t, {"units": "s", "long_name": "time"}),
              "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold temperature"}),
              "offset": ("offset", PROBE_OFFSETS, {"units": "1", "long_name": "cells from x_h"}),
              "quantile": ("quantile", QUANTILES, {"units": "1", "long_name": "quantile level"}),
              "sigma": ((), sig, {"units": "1", "long_name": "standard deviation of the initial alpha_s"}),
              "sigma_index": ((), sigma_index, {"units": "1"})}
    out = xr.Dataset(data, coords=coords, attrs=_attrs(cfg, f"hotspots products, sigma = {sig:g}"))
    out.attrs.update({
        "pooled_statistics": f"time-weighted over every time step; the first {DROP_CELLS} cells beside the piston are dropped",
        "kde_bandwidth_rule": "Gaussian kernel, h = MAD/0.6745 (4/(3N))^(1/5) (MATLAB ksdensity default); residence times reflected at 0",
        "probe_rule": "t_h: saved frame at or below analysis.probe.t; x_h (x: auto): the cell centre nearest to where <alpha_s>, "
                      "scanned from the piston, first falls below the midpoint of its initial value and its maximum at t_h",
        "excluded_realizations": f"{n_failed} failed realizations excluded of {n_total}",
    })
    return out


def _write(ds, output) -> bool:
    try:
        write_netcdf(ds, output, "float64")
    except OSError as e:
        print(f"error: {output}: cannot write: {e.strerror or e}", file=sys.stderr)
        return False
    return True


def reduce_sigma(cfg, sigma_index, files, output) -> int:
    """CLI entry of ``hotspots reduce``: returns the exit code."""
    try:
        ds = open_chunks(files)
    except (OSError, ValueError) as e:
        print(f"error: cannot open the chunk files: {e}", file=sys.stderr)
        return 2
    n_failed = int((ds.status.values != 0).sum())
    frac = n_failed / ds.sizes["realization"]
    if frac > cfg.monte_carlo.max_failed_fraction:
        codes, counts = np.unique(ds.status.values[ds.status.values != 0], return_counts=True)
        print(f"numerical failure: {n_failed} of {ds.sizes['realization']} realizations failed at sigma index "
              f"{sigma_index} ({frac:.1%} > monte_carlo.max_failed_fraction = {cfg.monte_carlo.max_failed_fraction}); "
              f"status codes {dict(zip(codes.tolist(), counts.tolist()))}", file=sys.stderr)
        return EXIT_NUMERICAL
    try:
        out = reduce_dataset(cfg, ds, sigma_index)
    except ReductionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not _write(out, output):
        return 2
    print(f"[hotspots] reduce sigma[{sigma_index}] = {float(out.sigma):g}: {int(out.n_realizations)} realizations, "
          f"{int(out.n_failed)} failed -> {output}", file=sys.stderr)
    return 0


SUMMARY_EXCLUDE_DIMS = {"x", "t", "T_point", "tau_point", "realization_ok", "offset", "failed"}


def summarize(cfg, files, output) -> int:
    """CLI entry of ``hotspots summarize``: stack the scalar and per-threshold products along sigma."""
    parts = []
    for f in files:
        try:
            with xr.open_dataset(f) as p:
                if "sigma_index" not in p.variables:
                    raise ValueError("not a hotspots product (no sigma_index)")
                keep = [v for v in p.data_vars if not (set(p[v].dims) & SUMMARY_EXCLUDE_DIMS)]
                parts.append(p[keep].load())
        except (OSError, ValueError) as e:
            print(f"error: {f}: cannot read a product: {e}", file=sys.stderr)
            return 2
    parts.sort(key=lambda p: int(p.sigma_index))
    idx = [int(p.sigma_index) for p in parts]
    if idx != list(range(len(cfg.porosity.sigma))):
        print(f"error: summarize needs one product per sigma index 0..{len(cfg.porosity.sigma) - 1}, got {idx}",
              file=sys.stderr)
        return 2
    s = xr.concat(parts, dim="sigma", coords="minimal", compat="override", join="override")
    s = s.drop_vars("sigma_index", errors="ignore")
    s.encoding = {}  # the per-sigma files declare their empty "failed" dimension unlimited
    s["sigma"].attrs = {"units": "1", "long_name": "standard deviation of the initial alpha_s"}
    s.attrs = _attrs(cfg, "hotspots summary across sigma")
    s.attrs["pooled_statistics"] = parts[0].attrs.get("pooled_statistics", "")
    s.attrs["kde_bandwidth_rule"] = parts[0].attrs.get("kde_bandwidth_rule", "")
    s.attrs["probe_rule"] = parts[0].attrs.get("probe_rule", "")
    s.attrs["energy_budget_note"] = ("energy_budget_exceeded = 1 means the hot-spot model deposited more heat than the "
                                     "shock delivers (u_p^2/2): the preset is not energy-consistent")
    if not _write(s, output):
        return 2
    print(f"[hotspots] summary over {len(parts)} sigma values -> {output}", file=sys.stderr)
    return 0
