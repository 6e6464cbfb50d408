"""Figure of the rare-event product: P[E] against T_ig per sigma on a log axis, subset simulation with its
95 % interval, beside plain Monte Carlo exceedance fractions (Wilson 95 % intervals) where those exist."""
from __future__ import annotations

import numpy as np
import xarray as xr


def plot_rare_events(cfg, product, mc_files, output) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..rare.study import mc_exceedance
    from .footer import draw_footer, footer_text

    ds = xr.open_dataset(product).load()
    T = ds.T_ig.values
    mc = mc_exceedance(mc_files, ds.attrs["performance"], T) if mc_files else {}
    fig, ax = plt.subplots(figsize=(7, 4.8))
    colors = plt.cm.viridis(np.linspace(0, 0.9, ds.sizes["sigma"]))
    for s, c in zip(range(ds.sizes["sigma"]), colors):
        sig = float(ds.sigma.values[s])
        P = ds.P.values[s]
        ok = P > 0
        lo, hi = ds.P_lo.values[s], ds.P_hi.values[s]
        ax.plot(T[ok], P[ok], "-o", ms=3, color=c, label=f"sigma = {sig:g}: subset simulation "
                f"({int(ds.n_runs.values[s])} runs)")
        ax.fill_between(T[ok], lo[ok], hi[ok], color=c, alpha=0.2, lw=0)
        m = mc.get(round(sig, 12))
        if m is not None:
            k, n, p, mlo, mhi = m
            pos = p > 0
            ax.errorbar(T[pos], p[pos], yerr=[p[pos] - mlo[pos], mhi[pos] - p[pos]], fmt="s", mfc="none", color=c,
                        ms=5, capsize=2, label=f"sigma = {sig:g}: plain Monte Carlo ({int(n[0])} runs)")
            if (~pos).any():
                ax.plot(T[~pos], mhi[~pos], "v", mfc="none", color=c, ms=5)
    ax.set_yscale("log")
    ax.set_xlabel("T_ig (K)")
    perf = ds.attrs["performance"]
    what = "max over bed and time of T_ps" if perf == "T_ps_max" else "front-following probe T_ps"
    ax.set_ylabel(f"P[{what} > T_ig]")
    ax.set_title(f"Ignition probability by subset simulation (preset {ds.attrs.get('preset', '?')}); shaded: 95 %; "
                 "v: MC upper bound at 0", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=1)
    draw_footer(fig, footer_text(ds.attrs, f"performance {perf}"))
    fig.savefig(output, dpi=120)
    plt.close(fig)
