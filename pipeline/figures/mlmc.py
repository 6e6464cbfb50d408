"""The standard multilevel Monte Carlo figure of ``mlmc.nc`` (Giles 2015, Fig. 1 style): per output, log2 of
the variance and of the absolute mean of P_l (dashed) and of the correction Y_l = P_l - P_l-1 (solid)
against the level, one colour per sigma; last row the samples per level and the measured CPU time per
sample. Outputs with a threshold are drawn at each threshold (one row per threshold)."""
from __future__ import annotations

import numpy as np
import xarray as xr


def _rows(ds):
    rows = []
    for name in ds.data_vars:
        if name.endswith("_level_var"):
            base = name[: -len("_level_var")]
            if "T_ig" in ds[name].dims:
                rows += [(base, float(t)) for t in ds.T_ig.values]
            else:
                rows.append((base, None))
    return rows


def plot_mlmc(product, output) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .footer import draw_footer, footer_text

    with xr.open_dataset(product) as ds:
        ds = ds.load()
    rows = _rows(ds)
    fig, axes = plt.subplots(len(rows) + 1, 2, figsize=(9.0, 2.4 * (len(rows) + 1)), squeeze=False)
    level = ds.level.values
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for r, (base, T) in enumerate(rows):
        pick = (lambda v: v.sel(T_ig=T)) if T is not None else (lambda v: v)
        label = base if T is None else f"{base}, T = {T:g} K"
        for s, sig in enumerate(ds.sigma.values):
            c = colours[s % len(colours)]
            for col, (corr, fine, what) in enumerate(((f"{base}_level_var", f"{base}_fine_var", "variance"),
                                                       (f"{base}_level_mean", f"{base}_fine_mean", "|mean|"))):
                ax = axes[r, col]
                y = np.abs(pick(ds[corr]).isel(sigma=s).values)
                p = np.abs(pick(ds[fine]).isel(sigma=s).values)
                with np.errstate(divide="ignore", invalid="ignore"):
                    ax.plot(level[1:], np.log2(y[1:]), "o-", color=c, label=f"sigma = {sig:g}: Y_l")
                    ax.plot(level, np.log2(p), "x--", color=c, label=f"sigma = {sig:g}: P_l")
                ax.set_ylabel(f"log2 {what}")
                ax.set_title(label, fontsize=9)
        axes[r, 0].legend(fontsize=6)
    for s, sig in enumerate(ds.sigma.values):
        c = colours[s % len(colours)]
        axes[-1, 0].semilogy(level, ds.n_samples.isel(sigma=s).values, "o-", color=c, label=f"sigma = {sig:g}")
        axes[-1, 1].semilogy(level, ds.cpu_time_per_sample.isel(sigma=s).values, "o-", color=c)
    axes[-1, 0].set_ylabel("N_l (samples)")
    axes[-1, 1].set_ylabel("CPU s per sample")
    axes[-1, 0].legend(fontsize=6)
    for ax in axes.ravel():
        ax.set_xticks(level)
    for ax in axes[-1]:
        ax.set_xlabel("level l (cells: " + ", ".join(str(int(c)) for c in ds.cells.values) + ")")
    fig.suptitle(f"multilevel Monte Carlo: preset {ds.attrs.get('preset')}, study {ds.attrs.get('study')}", fontsize=10)
    draw_footer(fig, footer_text(ds.attrs))
    fig.savefig(output, dpi=110)
    plt.close(fig)
