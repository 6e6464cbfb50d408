"""Parameter sweeps over config keys: the stacked summary (``hotspots summarize`` with a sweep config) and
the figures against the swept keys (``hotspots figures`` with a sweep config).

A sweep point is a complete study (config.py :class:`~pipeline.config.Sweep`, workflow.py); its
summary has dims (sigma, T_ig, ...).  The sweep summary stacks the point summaries with one dimension per
swept key in ``product`` mode (the first key outermost), or one ``point`` dimension carrying every swept
key as a coordinate in ``zip`` mode.  A swept key's coordinate is named by its key path with dots
replaced by underscores (``boundary.left.velocity`` -> ``boundary_left_velocity``), holds the resolved
values in SI units and carries ``key_path`` and ``units`` attributes.  Every point keeps the study's seed,
so the points share their porosity fields (common random numbers: differences between points are not
sampling noise of different fields).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import xarray as xr

from ..config import ConfigError, config_from_dict, key_unit, yaml_load
from ..errors import BadInput


def key_units(key: str) -> str:
    """The unit of a swept key: its row of the config table (pipeline/config.py ``KEYS``)."""
    return key_unit(key)


def dim_names(keys) -> list[str]:
    names: list[str] = []
    for key in keys:
        name = key.replace(".", "_")
        while name in names:
            name += "_"
        names.append(name)
    return names


def _lookup(d, key):
    for part in key.split("."):
        d = d[part]
    return d


def _coord(name, key, values, dim):
    return xr.Variable(dim, np.asarray(values), {"units": key_units(key), "long_name": f"swept config key {key}",
                                                 "key_path": key})


def summarize_sweep(cfg, files) -> xr.Dataset:
    """The sweep summary: the points' summaries ``files`` (any order) stacked; BadInput unless they are one
    readable summary per point of the sweep (the CLI writes the result)."""
    from ..run.netcdf import global_attrs

    sweep = cfg.sweep
    points = [tuple(v for _, v in p) for p in sweep.points()]
    found: dict[int, xr.Dataset] = {}
    for f in files:
        try:
            with xr.open_dataset(f) as ds:
                if "sigma" not in ds.dims or "config" not in ds.attrs:
                    raise ValueError("not a hotspots summary (no sigma dimension or config attribute)")
                point_cfg = config_from_dict(yaml_load(ds.attrs["config"]))
                values = tuple(_lookup(point_cfg.to_dict(), k) for k in sweep.keys)
                ds = ds.load()
        except (OSError, ValueError, KeyError, ConfigError) as e:
            raise BadInput(f"{f}: cannot read a point summary: {str(e).splitlines()[0]}") from None
        if values not in points:
            raise BadInput(f"{f}: its config is not a point of this sweep ({dict(zip(sweep.keys, values))})")
        found[points.index(values)] = ds
    missing = [n for n in range(len(points)) if n not in found]
    if missing:
        raise BadInput(f"summarize needs one summary per sweep point, missing points {missing}")
    names = dim_names(sweep.keys)
    parts = [found[n].drop_vars([v for v in ("sigma_index",) if v in found[n]]) for n in range(len(points))]
    kw = dict(coords="minimal", compat="override", join="override", combine_attrs="override")
    if sweep.mode == "zip":
        s = xr.concat(parts, dim="point", **kw)
        s = s.assign_coords({"point": ("point", np.arange(len(points)), {"units": "1", "long_name": "sweep point"})})
        for name, key, values in zip(names, sweep.keys, sweep.values):
            s = s.assign_coords({name: _coord(name, key, values, "point")})
    else:
        nested: object = parts
        for size in reversed(sweep.shape()[1:]):  # nest the flat list, last key innermost
            nested = [nested[i:i + size] for i in range(0, len(nested), size)]
        s = xr.combine_nested(nested, concat_dim=names, **kw)
        for name, key, values in zip(names, sweep.keys, sweep.values):
            s = s.assign_coords({name: _coord(name, key, values, name)})
    s.encoding = {}
    s.attrs = global_attrs(cfg, "hotspots summary across the sweep and sigma")
    s.attrs["sweep_mode"] = sweep.mode
    s.attrs["sweep_keys"] = " ".join(sweep.keys)
    s.attrs["sweep_dims"] = " ".join(names if sweep.mode == "product" else ["point"])
    for key in ("pooled_statistics", "kde_bandwidth_rule", "probe_rule", "energy_budget_note"):
        if key in parts[0].attrs:
            s.attrs[key] = parts[0].attrs[key]
    return s


def _series(s, var, names, mode):
    """(x values, x label, [(label, y DataArray over the first swept key)]) for every sigma and every
    combination of the other swept keys."""
    first = names[0]
    x = s[first].values
    label = f"{s[first].attrs['key_path']} [{s[first].attrs['units']}]"
    da = s[var]
    if mode == "zip":
        da = da.swap_dims({"point": first})
        others: list[dict] = [{}]
    else:
        rest = names[1:]
        others = [dict()] if not rest else [dict(zip(rest, combo)) for combo in
                                             np.array(np.meshgrid(*[s[n].values for n in rest], indexing="ij"))
                                             .reshape(len(rest), -1).T]
    out = []
    for sel in others:
        sub = da.sel(sel) if sel else da
        tag = ", ".join(f"{s[k].attrs['key_path']}={v:g}" if isinstance(v, (float, np.floating)) else f"{k}={v}"
                        for k, v in sel.items())
        out.append((tag, sub))
    return x, label, out


def sweep_figures(cfg, summary_path, out_dir) -> None:
    """The paper's Fig. 4 (space-time means) and Fig. 6 (probe exceedance) panels against the swept key, and with the
    shell model P[runaway] with its Wilson interval against it.

    Raises :class:`~pipeline.errors.BadInput` when the summary is not a sweep summary or out_dir cannot be made.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..figures.footer import draw_footer, footer_text
    from ..figures.names import SWEEP_FIGURES

    means_png, probe_png = SWEEP_FIGURES
    try:
        s = xr.load_dataset(summary_path)
        names = s.attrs["sweep_dims"].split()
        names = dim_names(cfg.sweep.keys) if names == ["point"] else names
    except (OSError, ValueError, KeyError) as e:
        raise BadInput(f"{summary_path}: not a hotspots sweep summary: {e}") from None
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"{out}: cannot create the output folder: {e.strerror}") from None
    mode = cfg.sweep.mode
    title = f"{cfg.study} (preset {cfg.preset}), sweep over {', '.join(cfg.sweep.keys)}"
    sig = s["sigma"].values
    colors = plt.cm.viridis(np.linspace(0.1, 0.9, len(sig)))
    styles = ["-", "--", ":", "-."]

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, var, ylabel in ((axes[0], "mean_T_ps_spacetime", "space-time mean <T_ps>_s [K]"),
                            (axes[1], "mean_rate_spacetime", "space-time mean <Rdot>_s [s⁻¹]")):
        x, xlabel, series = _series(s, var, names, mode)
        _, _, lo = _series(s, f"{var}_lo", names, mode)
        _, _, hi = _series(s, f"{var}_hi", names, mode)
        for j, ((tag, y), (_, yl), (_, yh)) in enumerate(zip(series, lo, hi)):
            for i, sv in enumerate(sig):
                yi = y.sel(sigma=sv).values
                ax.errorbar(x, yi, yerr=[yi - yl.sel(sigma=sv).values, yh.sel(sigma=sv).values - yi], color=colors[i],
                            ls=styles[j % 4], marker="o", capsize=2,
                            label=f"σ = {sv:g}" + (f", {tag}" if tag else ""))
        ax.set(xlabel=xlabel, ylabel=ylabel)
        if var == "mean_rate_spacetime" and np.all(s[var].values > 0):
            ax.set_yscale("log")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Fig. 4 panels against the swept key: {title}", fontsize=9)
    draw_footer(fig, footer_text(s.attrs))
    fig.savefig(out / means_png, dpi=110)
    plt.close(fig)

    T_ig = s["T_ig"].values
    fig, axes = plt.subplots(1, len(T_ig), figsize=(3.2 * len(T_ig), 3.6), squeeze=False)
    for k, T in enumerate(T_ig):
        ax = axes[0, k]
        for var, marker, what in (("probe_exceedance", "o", "fixed probe"), ("front_exceedance", "s", "front")):
            x, xlabel, series = _series(s, var, names, mode)
            for j, (tag, y) in enumerate(series):
                for i, sv in enumerate(sig):
                    ax.plot(x, y.sel(sigma=sv, T_ig=T).values, color=colors[i], ls=styles[j % 4], marker=marker,
                            mfc="white" if what == "front" else colors[i],
                            label=f"σ = {sv:g}, {what}" + (f", {tag}" if tag else ""))
        ax.set(xlabel=xlabel, ylabel=f"P[T_ps > {T:g} K]", ylim=(-0.02, 1.02), title=f"T_ig = {T:g} K")
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(f"Fig. 6: exceedance at the probe against the swept key: {title}", fontsize=9)
    draw_footer(fig, footer_text(s.attrs))
    fig.savefig(out / probe_png, dpi=110)
    plt.close(fig)

    if cfg.hotspot.model == "shell" or "P_runaway" in s:
        from ..figures.names import SWEEP_RUNAWAY_FIGURES

        fig, ax = plt.subplots(1, 1, figsize=(6.0, 4.2))
        if "P_runaway" in s:
            x, xlabel, series = _series(s, "P_runaway", names, mode)
            _, _, lo = _series(s, "P_runaway_lo", names, mode)
            _, _, hi = _series(s, "P_runaway_hi", names, mode)
            for j, ((tag, y), (_, yl), (_, yh)) in enumerate(zip(series, lo, hi)):
                for i, sv in enumerate(sig):
                    yi = y.sel(sigma=sv).values
                    ax.errorbar(x, yi, yerr=[yi - yl.sel(sigma=sv).values, yh.sel(sigma=sv).values - yi],
                                color=colors[i], ls=styles[j % 4], marker="o", capsize=2,
                                label=f"σ = {sv:g}" + (f", {tag}" if tag else ""))
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "P_runaway is not in the sweep summary", transform=ax.transAxes, ha="center")
            xlabel = ", ".join(cfg.sweep.keys)
        ax.set(xlabel=xlabel, ylabel="P[runaway] (Wilson 95 % interval)", ylim=(-0.02, 1.02))
        ax.grid(alpha=0.3)
        fig.suptitle(f"thermal runaway of the pore shells against the swept key: {title}", fontsize=9)
        draw_footer(fig, footer_text(s.attrs))
        fig.savefig(out / SWEEP_RUNAWAY_FIGURES[0], dpi=110)
        plt.close(fig)
    print(f"[hotspots] sweep figures -> {out}", file=sys.stderr)
