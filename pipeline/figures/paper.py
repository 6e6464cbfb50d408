"""The paper's figures (Bakarji & Tartakovsky 2019, Figs. 3-7) and a convergence plot, as PNG files.

Entry point: :func:`make_figures`, called by ``hotspots figures CONFIG --out-dir DIR --summary S.nc P.nc...``.
Each figure function (``fig3_profiles`` ... ``convergence_probe``) takes the :class:`Study` (from
:func:`open_study`) and the PNG path, writes the PNG and returns ``(figure, caption)``; the caller closes the
figure (tests read the plotted data from its axes).

Inputs are the per-sigma products of ``hotspots reduce`` (fields over (x, t), probe samples and KDEs,
residence-time KDEs) and the across-sigma summary of ``hotspots summarize`` (scalars and per-threshold
values stacked along ``sigma``).  A value that the summary lacks is taken from the products.

Every figure is titled with the preset and study that produced it and carries a footer naming the config
(study, sigma list, realizations, grid, thresholds, energy-budget flag) and the code that drew it (commit,
library versions, CPU: :func:`pipeline.provenance.provenance_line`, footer.py).  Intervals are drawn wherever the
products provide them (Wilson intervals of the probe fractions, bootstrap intervals of the space-time
means and pooled fractions).  Degenerate data never stop the figures: an all-NaN KDE (no samples above a
threshold), zero probabilities on a log axis (drawn as hollow markers at a stated floor), a missing
variable or a single sigma are drawn as far as they go and noted in the panel.

``out_dir/captions.txt`` gets one line per PNG: what it shows and which preset/config produced it.

Units on the axes: x in mm, t and residence times in µs, temperatures in K, rates in s^-1.
"""
from __future__ import annotations

import math
import sys
import traceback
from pathlib import Path

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

import xarray as xr  # noqa: E402

from solver.state import BED_FRACTION  # noqa: E402  (bed material where inflow_fraction < BED_FRACTION)

from ..products import front, stats  # noqa: E402
from ..errors import BadInput, IncompleteOutput  # noqa: E402
from ..provenance import provenance_line  # noqa: E402
from .footer import draw_footer  # noqa: E402
from .names import FIGURES, MATERIAL_FIGURES, RUNAWAY_FIGURES, study_figures  # noqa: E402  (the file names)

__all__ = ["make_figures", "open_study", "FIGURES"]

UNRELIABLE = "red ring: 95 % interval not reliable\n(Hill tail index < 2, <name>_interval_reliable = 0)"
#: The paper's Fig. 5 coefficient of variation.
FIG5_CV = 0.0375
#: Preferred residence-time threshold (the authors' get_2pntcorr.m).
FIG7_T_IG = 650.0
#: Dynamic range of the log colour scale of <Rdot>_s (values below vmax * this are floored).
RATE_DECADES = 1e-20

UM = 1e6  # s -> µs
MM = 1e3  # m -> mm


class InputError(BadInput):
    """An input file that cannot be read or is not a hotspots product/summary (bad input: exit code 2)."""


# ----------------------------------------------------------------------------------------------------
# Inputs
# ----------------------------------------------------------------------------------------------------


def _open(path) -> xr.Dataset:
    try:
        with xr.open_dataset(path) as ds:
            return ds.load()
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(f"{path}: cannot read as NetCDF: {msg}") from None


class Study:
    """The loaded products (sorted by sigma), the summary and the labels of one figure set."""

    def __init__(self, cfg, summary: xr.Dataset, products: list[xr.Dataset], summary_path, product_paths):
        self.cfg = cfg
        for p, path in zip(products, product_paths):
            if "sigma" not in p.coords and "sigma" not in p:
                raise InputError(f"{path}: not a hotspots product (no sigma coordinate)")
            if p["sigma"].ndim != 0:
                raise InputError(f"{path}: not a per-sigma product (sigma has dimensions {p['sigma'].dims})")
        order = np.argsort([float(p["sigma"]) for p in products], kind="stable")
        self.products = [products[i] for i in order]
        self.sigma = np.array([float(p["sigma"]) for p in self.products])
        if "sigma" not in summary.coords and "sigma" not in summary:
            raise InputError(f"{summary_path}: not a hotspots summary (no sigma coordinate)")
        if summary["sigma"].ndim == 0:
            summary = summary.expand_dims("sigma")
        self.summary = summary.sortby("sigma")
        s_sig = self.summary["sigma"].values.astype(float)
        if s_sig.size != self.sigma.size or not np.allclose(s_sig, self.sigma):
            _warn(f"summary sigma {s_sig.tolist()} differs from the products' sigma {self.sigma.tolist()}; "
                  "the vs-sigma panels use the products")
            self.summary = xr.Dataset(coords={"sigma": self.sigma})
        self.n = len(self.products)
        attrs = dict(self.summary.attrs) or dict(self.products[0].attrs)
        self.attrs = attrs
        self.preset = str(attrs.get("preset", getattr(cfg, "preset", "?")))
        self.study = str(attrs.get("study", getattr(cfg, "study", "?")))
        for name, val in (("preset", self.preset), ("study", self.study)):
            if val != str(getattr(cfg, name, val)):
                _warn(f"the inputs were produced by {name} {val!r}, the config says {getattr(cfg, name)!r}; "
                      f"the figures are labelled {val!r}")
        cv = self.across("CV_s")
        mean = cfg.porosity.mean if getattr(cfg, "porosity", None) is not None else 0.8
        self.cv = cv.values.astype(float) if cv is not None else self.sigma / mean
        self.T_ig = self._thresholds()
        self.label = f"preset {self.preset}, study {self.study}"
        self.footer = self._footer()
        self.colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, max(self.n, 1)))
        self.t_colors = plt.get_cmap("plasma")(np.linspace(0.0, 0.8, max(self.T_ig.size, 1)))

    def _thresholds(self) -> np.ndarray:
        for ds in [self.summary, *self.products]:
            if "T_ig" in ds.coords:
                return np.atleast_1d(ds["T_ig"].values.astype(float))
        return np.asarray(getattr(self.cfg.analysis, "T_ig", ()), float)

    def _footer(self) -> str:
        cfg = self.cfg
        sig = list(cfg.porosity.sigma) if getattr(cfg, "porosity", None) is not None else self.sigma.tolist()
        nr = getattr(getattr(cfg, "monte_carlo", None), "realizations", "?")
        parts = [f"config: study {getattr(cfg, 'study', self.study)} (preset {getattr(cfg, 'preset', self.preset)})",
                 f"sigma = [{', '.join(f'{s:g}' for s in sig)}]",
                 f"{nr} realizations per sigma"]
        run = self.across("n_realizations")
        failed = self.across("n_failed")
        if run is not None and failed is not None:
            used = run.values.astype(int) - failed.values.astype(int)
            parts.append("used " + ", ".join(str(u) for u in used) + f" (failed {int(failed.values.sum())})")
        try:
            parts.append(f"{cfg.grid.cells} cells, L = {cfg.grid.length * MM:g} mm, t_end = {cfg.time.t_end * UM:g} µs")
        except AttributeError:
            pass
        if self.T_ig.size:
            parts.append("T_ig = " + "/".join(f"{T:g}" for T in self.T_ig) + " K")
        ex = self.across("energy_budget_exceeded")
        if ex is not None and np.any(ex.values > 0):
            bad = self.sigma[np.asarray(ex.values) > 0]
            parts.append("E_hs > u_p²/2 (not energy-consistent) at sigma " + ", ".join(f"{s:g}" for s in bad))
        parts.append(provenance_line(self.attrs))
        return "; ".join(parts)

    def across(self, name):
        """A per-sigma value as a DataArray along ``sigma`` (summary first, else stacked products), or None."""
        if name in self.summary:
            return self.summary[name]
        if self.products and all(name in p for p in self.products):
            return xr.concat([p[name] for p in self.products], dim="sigma", coords="minimal",
                             compat="override", join="override")
        return None

    def sig_label(self, i) -> str:
        return f"σ = {self.sigma[i]:g} (CV_s = {self.cv[i]:.4g})"


def _warn(msg):
    print(f"[hotspots] figures: warning: {msg}", file=sys.stderr)


# ----------------------------------------------------------------------------------------------------
# Drawing helpers
# ----------------------------------------------------------------------------------------------------


def _figure(ncols, width=5.6, height=4.4):
    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, height), squeeze=False)
    return fig, list(axes[0])


def _finish(fig, st: Study, what: str, path: Path, top=0.94):
    fig.suptitle(f"{what} — {st.label}", fontsize=12)
    draw_footer(fig, st.footer, top=top)
    fig.savefig(path, dpi=110)


def _note(ax, text, y=0.5):
    ax.text(0.5, y, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.25",
            bbox=dict(boxstyle="round", fc="0.96", ec="0.6"), wrap=True)


def _finite(a) -> bool:
    return a is not None and np.size(a) > 0 and bool(np.any(np.isfinite(np.asarray(a, float))))


def _val(ds, name, default=np.nan):
    if ds is not None and name in ds:
        v = np.asarray(ds[name].values, float)
        return float(v) if v.ndim == 0 else v
    return default


def _log_floor(values) -> float:
    """A floor one decade below the smallest positive finite value (1e-6 when there is none)."""
    v = np.concatenate([np.ravel(np.asarray(a, float)) for a in values if a is not None] or [np.array([])])
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return 1e-6
    return 10.0 ** (math.floor(math.log10(v.min())) - 1)


def _errorbar_log(ax, x, y, lo, hi, floor, color, marker, ls="-", ms=6):
    """Points with error bars on a log axis.

    Estimates <= ``floor`` (zeros included) are drawn hollow at ``floor``; lower bounds below it are clipped
    to it; the line (``ls``) joins only the estimates above the floor, so no trend is drawn through zeros.
    Returns (anything drawn, any estimate drawn at the floor).
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    lo = np.full_like(y, np.nan) if lo is None else np.asarray(lo, float)
    hi = np.full_like(y, np.nan) if hi is None else np.asarray(hi, float)
    ok = np.isfinite(y)
    pos = ok & (y > floor)
    low = ok & ~pos
    yp = np.where(pos, y, floor)
    lo_p = np.minimum(np.where(np.isfinite(lo) & (lo > floor), lo, floor), yp)
    hi_p = np.maximum(np.where(np.isfinite(hi), hi, yp), yp)
    if np.any(ok):
        for sel, alpha in ((pos, 0.9), (low, 0.45)):  # bars of zero estimates drawn lighter
            if np.any(sel):
                ax.errorbar(x[sel], yp[sel], yerr=[yp[sel] - lo_p[sel], hi_p[sel] - yp[sel]], color=color,
                            ls="none", marker="none", capsize=2.5, lw=1.0, alpha=alpha)
        if ls != "none":
            ax.plot(x, np.where(pos, y, np.nan), color=color, ls=ls, lw=1)
        ax.plot(x[pos], yp[pos], ls="none", marker=marker, color=color, ms=ms)
        ax.plot(x[low], yp[low], ls="none", marker=marker, mfc="white", mec=color, ms=ms)
    return bool(np.any(ok)), bool(np.any(low))


def _offsets(cv, n_series):
    """Horizontal offsets that keep ``n_series`` series at the same CV_s apart (fraction of the spacing)."""
    c = np.sort(np.asarray(cv, float)[np.isfinite(cv)])
    gap = float(np.min(np.diff(c))) if c.size > 1 else 0.0
    if not gap > 0:
        gap = 0.5 * abs(c[0]) if c.size and c[0] != 0 else 1e-3
    span = float(c[-1] - c[0]) if c.size > 1 else gap
    total = min(0.35 * gap, 0.12 * span)
    step = total / max(n_series - 1, 1)
    return (np.arange(n_series) - 0.5 * (n_series - 1)) * step


def _first_bed(p: xr.Dataset, k):
    """First cell holding bed material in frame k of the ensemble mean (:func:`front.first_bed_cell`; 0 without
    the tracer)."""
    if "mean_inflow_fraction" not in p:
        return 0
    return front.first_bed_cell(p["mean_inflow_fraction"].transpose("x", "t").values[:, k])


def _mark_unreliable(ax, st, name, x, y, floor=None, j=None):
    """Red rings on the estimates of ``name`` whose interval the product flags as not reliable; returns
    whether any was drawn."""
    flag = st.across(f"{name}_interval_reliable")
    if flag is None:
        return False
    f = flag.transpose("sigma", ...).values
    f = f[:, j] if (j is not None and f.ndim == 2) else f.reshape(f.shape[0], -1)[:, 0]
    y = np.asarray(y, float)
    if floor is not None:
        y = np.where(np.isfinite(y) & (y > floor), y, floor)
    bad = (f == 0) & np.isfinite(y)
    if np.any(bad):
        ax.plot(np.asarray(x)[bad], y[bad], ls="none", marker="o", ms=13, mfc="none", mec="red", mew=1.5)
    return bool(np.any(bad))


def _front_fit(p: xr.Dataset, init_mean):
    """Front positions x_f(t) of <alpha_s> and a line fit, by the rules of :mod:`pipeline.products.front`.

    The level is the midpoint of the initial mean and the compacted value (``alpha_s_compacted``, else
    :func:`front.front_levels` of <alpha_s> at the last time over the bed); x_f is
    :func:`front.front_position` from the first bed cell.  A frame enters the fit only where the front lies
    inside the bed: the first bed cell is above the level and the crossing is before the last cell.
    Returns (t, x_f, v, x0) or None.
    """
    if "mean_alpha_s" not in p:
        return None
    a = p["mean_alpha_s"].transpose("x", "t").values.astype(float)
    x = p["x"].values.astype(float)
    t = p["t"].values.astype(float)
    nx = x.size
    if nx < 3:
        return None
    a_init = init_mean if init_mean is not None else float(np.nanmean(a[:, 0]))
    a_comp = _val(p, "alpha_s_compacted")
    if not np.isfinite(a_comp):
        last = _first_bed(p, t.size - 1)
        if last >= nx:
            return None
        a_comp, _ = front.front_levels(a[:, -1], a_init, last)
    if not np.isfinite(a_comp) or a_comp <= a_init:
        return None
    level = 0.5 * (a_init + a_comp)
    tf, xf = [], []
    for k in range(t.size):
        col = a[:, k]
        start = _first_bed(p, k)  # the front is searched in the bed material
        if start >= nx or not np.isfinite(col[start]) or col[start] <= level:
            continue
        i = front.front_cell(col, level, start)
        if i < 0 or i >= nx - 1:
            continue
        tf.append(t[k])
        xf.append(front.front_position(col, x, level, start))
    if len(tf) < 3:
        return None
    v, x0 = np.polyfit(tf, xf, 1)
    return np.asarray(tf), np.asarray(xf), float(v), float(x0)


def _single_sigma_xlim(ax, st):
    if st.n == 1 and np.isfinite(st.cv[0]) and st.cv[0] > 0:
        ax.set_xlim(0.5 * st.cv[0], 1.5 * st.cv[0])


def _pick_threshold(T_ig, want=FIG7_T_IG):
    if T_ig.size == 0:
        return None
    hit = np.where(np.isclose(T_ig, want))[0]
    if hit.size:
        return int(hit[0])
    return 1 if T_ig.size > 1 else 0


# ----------------------------------------------------------------------------------------------------
# The figures
# ----------------------------------------------------------------------------------------------------


def fig3_profiles(st: Study, path: Path) -> tuple[plt.Figure, str]:
    fig, (ax_a, ax_T) = _figure(2)
    picks = sorted({0, st.n - 1})
    drawn = False
    t_last = None
    for i in picks:
        p = st.products[i]
        if "example_alpha_s" not in p or "example_T_ps" not in p:
            continue
        x = p["x"].values * MM
        t_last = float(p["t"].values[-1])
        a = p["example_alpha_s"].transpose("x", "t").values[:, -1]
        T = p["example_T_ps"].transpose("x", "t").values[:, -1]
        lab = f"{st.sig_label(i)}, t = {t_last * UM:.3g} µs"
        ax_a.plot(x, a, color=st.colors[i], lw=1.2, label=lab)
        ax_T.plot(x, T, color=st.colors[i], lw=1.2, label=lab)
        if "example_inflow_fraction" in p:
            inj = p["example_inflow_fraction"].transpose("x", "t").values[:, -1] >= BED_FRACTION
            if inj.any():
                edge = (np.where(inj)[0].max() + 1) * float(p["x"].values[1] - p["x"].values[0]) * MM
                for ax in (ax_a, ax_T):
                    ax.axvspan(0.0, edge, color="0.85", zorder=0,
                               label="injected through the piston face (not bed)" if i == picks[0] else None)
        drawn = drawn or _finite(a)
    when = f"t = {t_last * UM:.3g} µs" if t_last is not None else "last time"
    ax_a.set(xlabel="x [mm]", ylabel="α_s [-]", title=f"solid volume fraction α_s(x), {when}")
    ax_T.set(xlabel="x [mm]", ylabel="T_ps [K]", title=f"pore-surface temperature T_ps(x), {when}")
    for ax in (ax_a, ax_T):
        if drawn:
            ax.legend(fontsize=8, title="one realization (first valid)", title_fontsize=8)
        else:
            _note(ax, "no samples: no example realization in the products")
        ax.grid(alpha=0.3)
    _finish(fig, st, "Fig. 3: one realization at the last time", path)
    sig = " and ".join(f"{st.sigma[i]:g}" for i in picks)
    return fig, (f"Fig. 3: alpha_s(x) (left) and T_ps(x) (right) of the first valid realization at {when} "
            f"for sigma = {sig}")


def fig4_means(st: Study, path: Path) -> tuple[plt.Figure, str]:
    fig, (ax_r, ax_T, ax_Ts) = _figure(3, width=5.0)
    # (a) space-time mean rate vs CV_s
    r = st.across("mean_rate_spacetime")
    if r is not None and _finite(r.values):
        lo, hi = st.across("mean_rate_spacetime_lo"), st.across("mean_rate_spacetime_hi")
        lo = lo.values if lo is not None else None
        hi = hi.values if hi is not None else None
        floor = _log_floor([r.values, lo, hi])
        _, low = _errorbar_log(ax_r, st.cv, r.values, lo, hi, floor, "C0", "o", "-")
        bad = _mark_unreliable(ax_r, st, "mean_rate_spacetime", st.cv, r.values, floor)
        ax_r.set_yscale("log")
        handles = [Line2D([], [], color="C0", marker="o", label="<Rdot>_s (exact per-step integral), bootstrap 95 % CI")]
        if bad:
            handles.append(Line2D([], [], ls="none", marker="o", ms=10, mfc="none", mec="red", label=UNRELIABLE))
        if low:
            handles.append(Line2D([], [], color="C0", marker="o", mfc="white", ls="none",
                                  label=f"zero, drawn at floor {floor:.0e}"))
        ax_r.legend(handles=handles, fontsize=8)
    else:
        _note(ax_r, "no samples: mean_rate_spacetime missing or NaN")
    _single_sigma_xlim(ax_r, st)
    ax_r.set(xlabel="CV_s = σ / mean α_s [-]", ylabel="space-time mean <Rdot>_s [s⁻¹]",
             title="<Rdot>_s over (x, t) of the bed material")
    ax_r.grid(alpha=0.3, which="both")

    # (b) <T_ps>_s(x) at the middle output time, sigma indices 0, 2, 4 (or those available)
    idx = [i for i in (0, 2, 4) if i < st.n]
    if st.n - 1 not in idx and len(idx) < 3:
        idx.append(st.n - 1)
    t_mid = None
    drawn = False
    for i in idx:
        p = st.products[i]
        if "mean_T_ps" not in p:
            continue
        m = p["mean_T_ps"].transpose("x", "t")
        k = m.sizes["t"] // 2
        t_mid = float(p["t"].values[k])
        ax_T.plot(p["x"].values * MM, m.values[:, k], color=st.colors[i], lw=1.3, label=st.sig_label(i))
        drawn = True
    when = f"t = {t_mid * UM:.3g} µs" if t_mid is not None else "middle time"
    ax_T.set(xlabel="x [mm]", ylabel="<T_ps>_s [K]", title=f"<T_ps>_s(x) at the middle output time, {when}")
    if drawn:
        ax_T.legend(fontsize=8, title="ensemble mean (no interval in products)", title_fontsize=7)
    else:
        _note(ax_T, "not drawn: mean_T_ps is not in the products")
    ax_T.grid(alpha=0.3)

    # (c) space-time mean temperature vs CV_s: "nearly independent of sigma"
    Ts = st.across("mean_T_ps_spacetime")
    if Ts is not None and _finite(Ts.values):
        lo, hi = st.across("mean_T_ps_spacetime_lo"), st.across("mean_T_ps_spacetime_hi")
        y = Ts.values.astype(float)
        yerr = None
        if lo is not None and hi is not None:
            yerr = [np.clip(y - lo.values, 0, None), np.clip(hi.values - y, 0, None)]
            yerr = [np.nan_to_num(e) for e in yerr]
        ax_Ts.errorbar(st.cv, y, yerr=yerr, color="C3", marker="s", capsize=3, label="<T_ps>_s, bootstrap 95 % CI")
        if _mark_unreliable(ax_Ts, st, "mean_T_ps_spacetime", st.cv, y):
            ax_Ts.plot([], [], ls="none", marker="o", ms=10, mfc="none", mec="red", label=UNRELIABLE)
        ax_Ts.legend(fontsize=8)
    else:
        _note(ax_Ts, "no samples: mean_T_ps_spacetime missing or NaN")
    _single_sigma_xlim(ax_Ts, st)
    ax_Ts.set(xlabel="CV_s = σ / mean α_s [-]", ylabel="space-time mean <T_ps>_s [K]",
              title="<T_ps>_s over (x, t) vs CV_s")
    ax_Ts.grid(alpha=0.3)
    _finish(fig, st, "Fig. 4: ensemble means vs heterogeneity", path)
    return fig, (f"Fig. 4: space-time mean reaction rate <Rdot>_s vs CV_s (log, bootstrap 95 % CI), <T_ps>_s(x) at {when} "
            f"for sigma = {', '.join(f'{st.sigma[i]:g}' for i in idx)}, and space-time mean <T_ps>_s vs CV_s")


def fig5_fields(st: Study, path: Path) -> tuple[plt.Figure, str]:
    i = int(np.nanargmin(np.abs(st.cv - FIG5_CV))) if np.any(np.isfinite(st.cv)) else 0
    p = st.products[i]
    fig, (ax_r, ax_T) = _figure(2, width=6.0, height=4.8)
    x = p["x"].values * MM
    t = p["t"].values * UM
    init_mean = st.cfg.porosity.mean if getattr(st.cfg, "porosity", None) is not None else None
    fit = _front_fit(p, init_mean)
    x_h, t_h = _val(p, "x_h"), _val(p, "t_h")
    for ax, name, what in ((ax_r, "mean_rate", "<Rdot>_s [s⁻¹]"), (ax_T, "mean_T_ps", "<T_ps>_s [K]")):
        ax.set(xlabel="x [mm]", ylabel="t [µs]", title=f"{what.split(' ')[0]}(x, t), {st.sig_label(i)}")
        if name not in p or x.size == 0:
            _note(ax, f"not drawn: {name} is not in the product")
            continue
        z = p[name].transpose("x", "t").values.astype(float).T  # (t, x); NaN where no bed material
        if name == "mean_rate":
            pos = z[np.isfinite(z) & (z > 0)]
            if pos.size == 0:
                _note(ax, "no positive rate: nothing to draw on a log scale")
                continue
            vmax = float(pos.max())
            floor = max(float(pos.min()), vmax * RATE_DECADES)
            zz = np.where(np.isfinite(z), np.clip(z, floor, None), np.nan)
            mesh = ax.pcolormesh(x, t, zz, shading="nearest", norm=LogNorm(vmin=floor, vmax=vmax), cmap="inferno")
            label = f"{what} (log; floored at {floor:.1e})"
        else:
            mesh = ax.pcolormesh(x, t, z, shading="nearest", cmap="viridis")
            label = what
        fig.colorbar(mesh, ax=ax, label=label)
        if "mean_inflow_fraction" in p:
            ax.contourf(x, t, p["mean_inflow_fraction"].transpose("x", "t").values.T, levels=[BED_FRACTION, 2.0],
                        colors=["0.75"], zorder=2)
            ax.plot([], [], color="0.75", lw=6, label="injected material (mean inflow_fraction >= 0.5), masked")
        if fit is not None:
            _, _, v, x0 = fit
            tl = np.linspace(t.min(), t.max(), 50) / UM
            xl = (x0 + v * tl) * MM
            keep = (xl >= x.min()) & (xl <= x.max())
            ax.plot(xl[keep], tl[keep] * UM, color="white", ls="--", lw=1.0, alpha=0.9,
                    label=f"front fit x = v t + x0, v = {v:.0f} m/s")
        if np.isfinite(x_h) and np.isfinite(t_h):
            ax.plot([x_h * MM], [t_h * UM], marker="x", color="cyan", ms=9, mew=2, ls="none",
                    label=f"probe (x_h, t_h) = ({x_h * MM:.3g} mm, {t_h * UM:.3g} µs)")
        ax.legend(fontsize=7, loc="upper left", framealpha=0.7)
    if fit is None:
        for ax in (ax_r, ax_T):
            ax.text(0.98, 0.02, "no front fit (no <α_s> front found)", transform=ax.transAxes, ha="right",
                    fontsize=7, color="white")
    _finish(fig, st, "Fig. 5: ensemble-mean fields of the bed material (frames)", path)
    v_txt = f"; fitted front speed {fit[2]:.0f} m/s overlaid" if fit is not None else "; no front fit"
    return fig, (f"Fig. 5: <Rdot>_s(x, t) (log colour) and <T_ps>_s(x, t) for sigma = {st.sigma[i]:g} "
            f"(CV_s = {st.cv[i]:.4g}, closest to {FIG5_CV}), injected material masked (grey){v_txt}")


def fig6_probe(st: Study, path: Path) -> tuple[plt.Figure, str]:
    fig = plt.figure(figsize=(16.0, 7.6))
    grid = fig.add_gridspec(2, 3, width_ratios=(1.25, 1.0, 1.0))
    ax_c = fig.add_subplot(grid[:, 0])
    axes = [fig.add_subplot(grid[0, 1])]
    axes += [fig.add_subplot(grid[r, c], sharex=axes[0], sharey=axes[0]) for r, c in ((0, 2), (1, 1), (1, 2))]
    # left: KDE CDFs at the probe
    drawn = False
    missing = []
    for i, p in enumerate(st.products):
        for prefix, ls, what in (("probe", "-", "fixed point"), ("front", "--", "front-following")):
            g, c = f"{prefix}_T_grid", f"{prefix}_cdf"
            if g not in p or c not in p:
                if prefix == "probe":
                    missing.append(f"σ = {st.sigma[i]:g}: no {prefix} KDE")
                continue
            if not _finite(p[c].values):
                n = _val(p, f"{prefix}_n", 0.0)
                why = f"KDE undefined (zero spread, n = {int(n)})" if np.isfinite(n) and n > 0 else "no samples"
                missing.append(f"σ = {st.sigma[i]:g} {what}: {why}")
                continue
            ax_c.plot(p[g].values, p[c].values, color=st.colors[i], ls=ls, lw=1.3)
            drawn = True
    for j, T in enumerate(st.T_ig):
        ax_c.axvline(T, color=st.t_colors[j], ls=":", lw=1.2)
        ax_c.text(T, 0.02, f" {T:g} K", color=st.t_colors[j], rotation=90, fontsize=7, va="bottom",
                  transform=ax_c.get_xaxis_transform())
    if drawn:
        handles = []
        for i, p in enumerate(st.products):
            x_h = _val(p, "x_h")
            extra = f", x_h = {x_h * MM:.3g} mm" if np.isfinite(x_h) else ""
            handles.append(Line2D([], [], color=st.colors[i], lw=2, label=f"σ = {st.sigma[i]:g}{extra}"))
        handles += [Line2D([], [], color="0.3", ls="-", label="fixed-point probe"),
                    Line2D([], [], color="0.3", ls="--", label="front-following probe")]
        ax_c.legend(handles=handles, fontsize=7, loc="upper left", framealpha=0.85)
    if missing:
        _note(ax_c, "\n".join(missing), y=0.35 if drawn else 0.5)
    t_h = _val(st.products[0], "t_h")
    when = f"t_h = {t_h * UM:.3g} µs" if np.isfinite(t_h) else "t_h"
    ax_c.set(xlabel="T_ps [K]", ylabel="F(T_ps) [-]", ylim=(-0.02, 1.02),
             title=f"KDE CDF of T_ps at the probe, {when} (dotted: T_ig)")
    ax_c.grid(alpha=0.3)

    # right: P[T_ps > T_ig] vs CV_s, one panel per estimator (shared log axis), one colour per threshold
    panels = _exceedance_panels(st)
    floor = _exceedance_floor(panels)
    offs = _offsets(st.cv, max(st.T_ig.size, 1))
    any_empty = any_bad = drawn = False
    omitted: dict = {}
    for ax, (name, marker, ls, what, d) in zip(axes, panels):
        if d is None:
            _note(ax, f"not drawn: {name} is not in the inputs")
        else:
            y, lo, hi, empty, no_samples = d
            for j in range(min(st.T_ig.size, y.shape[1])):
                x = st.cv + offs[j]
                col = st.t_colors[j]
                yj = y[:, j]
                pos = np.isfinite(yj) & (yj >= floor)  # drawn estimates (the KDE tail may fall below the axis)
                line = np.where(pos, yj, np.nan)
                if np.any(pos):
                    ax.plot(x, line, color=col, ls=ls, lw=1.1, marker=marker, ms=5)
                    drawn = True
                if lo is not None and hi is not None and np.any(pos):
                    lo_j = np.clip(np.where(np.isfinite(lo[:, j]), lo[:, j], yj), floor, None)
                    hi_j = np.where(np.isfinite(hi[:, j]), hi[:, j], yj)
                    ax.vlines(x[pos], lo_j[pos], hi_j[pos], color=col, lw=1.0, alpha=0.8)
                ej = empty[:, j] & np.isfinite(hi[:, j]) & (hi[:, j] > 0) if hi is not None else empty[:, j] & False
                if np.any(ej):  # 0 of n: a one-sided bound, the Wilson 95 % upper bound
                    ax.plot(x[ej], hi[ej, j], ls="none", marker=CARET, ms=7, color=col, mfc=col)
                    any_empty = drawn = True
                if name == "pooled_exceedance":
                    any_bad = _mark_unreliable(ax, st, name, x, line, None, j) or any_bad
                zero = empty[:, j] & ~ej
                below = np.isfinite(yj) & (yj > 0) & (yj < floor)
                for mask, why in ((zero, "0 (no upper bound)"), (below, f"below {floor:.0e}")):
                    for i in np.flatnonzero(mask):
                        omitted.setdefault((f"σ = {st.sigma[i]:g}", why), []).append(f"{st.T_ig[j]:g}")
            for i in np.flatnonzero(no_samples):
                omitted.setdefault((f"σ = {st.sigma[i]:g}", "no samples"), [])
        notes = [f"{sig}: {why}" + (f" at T_ig = {'/'.join(Ts)} K" if Ts else "") for (sig, why), Ts in omitted.items()]
        omitted.clear()
        if notes:
            _note(ax, "not drawn: " + "\n".join(notes), y=0.1)
        ax.set_yscale("log")
        ax.set_ylim(floor, 1.5)
        _single_sigma_xlim(ax, st)
        ax.set_title(what, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    for ax in axes[2:]:
        ax.set_xlabel("CV_s = σ / mean α_s [-]")
    for ax in axes[::2]:
        ax.set_ylabel("P[T_ps > T_ig] [-]")
    handles = [Line2D([], [], color=st.t_colors[j], lw=2, marker="o", ms=4, label=f"T_ig = {T:g} K")
               for j, T in enumerate(st.T_ig)]
    handles.append(Line2D([], [], color="0.3", lw=1, label="estimate, 95 % interval (bar)"))
    if any_empty:
        handles.append(Line2D([], [], color="0.3", ls="none", marker=CARET, ms=7,
                              label="0 of n above: P below the caret (Wilson 95 % upper bound)"))
    if any_bad:
        handles.append(Line2D([], [], ls="none", marker="o", ms=10, mfc="none", mec="red", label=UNRELIABLE))
    fig.legend(handles=handles, fontsize=7.5, loc="upper center", bbox_to_anchor=(0.64, 0.94),
               ncol=(len(handles) + 1) // 2,  # two rows: one row ran past the figure's right edge
               frameon=False, title="P[T_ps > T_ig] vs CV_s (thresholds offset in CV_s for legibility)",
               title_fontsize=8)
    if not drawn:
        _note(axes[0], "no samples: no exceedance estimates in the inputs", y=0.5)
    _finish(fig, st, "Fig. 6: pore-surface temperature at the probe and exceedance", path, top=0.88)
    return fig, ("Fig. 6: KDE CDF of T_ps at the probe (x_h, t_h) per sigma (fixed point solid, front-following dashed, "
            "T_ig dotted), and P[T_ps > T_ig] vs CV_s, one panel per estimator and one colour per T_ig: probe and "
            "front-following empirical fractions with Wilson 95 % intervals, pooled space-time fraction with "
            "bootstrap interval, probe 1 - F_KDE (log scale; an estimate of 0 of n is a downward caret at its "
            "Wilson 95 % upper bound)")


#: the marker of a one-sided bound (an estimate 0 of n drawn at its upper bound)
CARET = 7  # matplotlib CARETDOWN
#: (product variable, marker, line style, panel title) of the four estimators of Fig. 6
EXCEEDANCE_ESTIMATORS = (
    ("probe_exceedance", "o", "-", "fixed probe: empirical fraction (Wilson 95 %)"),
    ("front_exceedance", "s", "--", "front-following probe: empirical fraction (Wilson 95 %)"),
    ("pooled_exceedance", "^", ":", "pooled space-time fraction (bootstrap 95 %)"),
    ("probe_kde_exceedance", "D", "-.", "fixed probe: 1 − F_KDE(T_ig) (no interval)"),
)


def _exceedance_panels(st: Study):
    """Per estimator of :data:`EXCEEDANCE_ESTIMATORS`: (name, marker, ls, title, data or None), data =
    (y, lo, hi, empty, no_samples) over (sigma, T_ig): the estimate (NaN where the probe has no samples), its
    interval (or None), where it is 0 (for the empirical fractions: 0 of n > 0 samples above), and the sigma
    without samples."""
    out = []
    for name, marker, ls, what in EXCEEDANCE_ESTIMATORS:
        d = st.across(name)
        if d is None or "T_ig" not in d.dims:
            out.append((name, marker, ls, what, None))
            continue
        y = d.transpose("sigma", "T_ig").values.astype(float)
        lo, hi = (st.across(f"{name}{s}") for s in ("_lo", "_hi"))
        lo = None if lo is None else lo.transpose("sigma", "T_ig").values.astype(float)
        hi = None if hi is None else hi.transpose("sigma", "T_ig").values.astype(float)
        n = st.across(name.split("_")[0] + "_n") if name != "pooled_exceedance" else None
        no_samples = np.zeros(st.n, bool) if n is None else np.asarray(n.values).reshape(-1) == 0
        y[no_samples] = np.nan  # a probe without samples reports 0/max(n, 1): no estimate, not a zero
        empty = np.isfinite(y) & (y == 0)
        out.append((name, marker, ls, what, (y, lo, hi, empty, no_samples)))
    return out


def _exceedance_floor(panels) -> float:
    """The bottom of Fig. 6's exceedance axis: a decade below the smallest positive value drawn from the
    empirical and pooled estimates (estimates, lower bounds, upper bounds of empty estimates); the KDE tails,
    which are not resolved far below them, do not lower it.  1e-3 when nothing is positive."""
    vals = []
    for name, _, _, _, d in panels:
        if d is None or name == "probe_kde_exceedance":
            continue
        y, lo, hi, empty, _ = d
        vals.append(y)
        if lo is not None:
            vals.append(lo)
        if hi is not None:
            vals.append(np.where(empty, hi, np.nan))
    floor = _log_floor(vals)
    return 1e-3 if floor == 1e-6 and not any(np.any(np.isfinite(v) & (v > 0)) for v in vals) else floor


def fig7_residence(st: Study, path: Path) -> tuple[plt.Figure, str]:
    fig, (ax_c, ax_d) = _figure(2, width=6.0)
    j = _pick_threshold(st.T_ig)
    T = st.T_ig[j] if j is not None else float("nan")

    def at_j(ds, name):
        v = _val(ds, name)
        return float(v[j]) if np.ndim(v) and j is not None and j < np.size(v) else float("nan")

    handles = []
    drawn = False
    for i, p in enumerate(st.products):
        col = st.colors[i]
        got = False
        for name, ls in (("time_above", "-"), ("longest_above", "--")):
            g, c, d = f"{name}_grid", f"{name}_cdf", f"{name}_pdf"
            if j is None or g not in p or c not in p:
                continue
            grid = p[g].transpose("T_ig", "tau_point").values[j] * UM
            cdf = p[c].transpose("T_ig", "tau_point").values[j]
            if not _finite(cdf):
                continue
            ax_c.plot(grid, cdf, color=col, ls=ls, lw=1.3)
            if d in p:
                ax_d.plot(grid, p[d].transpose("T_ig", "tau_point").values[j] / UM, color=col, ls=ls, lw=1.3)
            got = True
        frac, lo, hi = (at_j(p, f"fraction_any_above{s}") for s in ("", "_lo", "_hi"))
        n_pos = at_j(p, "time_above_n")
        label = f"σ = {st.sigma[i]:g}: {frac:.3g} [{lo:.3g}, {hi:.3g}]"
        if at_j(p, "fraction_any_above_interval_reliable") == 0:
            label += " (interval not reliable: tail index < 2)"
        if np.isfinite(n_pos):
            label += f", n = {int(n_pos)}"
        if not got:
            label += " — no samples above"
        handles.append(Line2D([], [], color=col, lw=2 if got else 0, marker=None if got else "o",
                              mfc="white", label=label))
        drawn = drawn or got
    styles = [Line2D([], [], color="0.3", ls="-", label="total time above T_ig"),
              Line2D([], [], color="0.3", ls="--", label="longest contiguous interval")]
    ax_c.legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.9,
                title="fraction of (cell, realization) pairs with τ > 0\n[bootstrap 95 %], n = pairs",
                title_fontsize=7)
    ax_d.legend(handles=styles, fontsize=7, loc="upper right")
    for ax in (ax_c, ax_d):
        if not drawn:
            _note(ax, f"no samples: no (cell, realization) pair above {T:g} K", y=0.7)
        ax.grid(alpha=0.3)
        ax.set_xlabel(f"time above T_ig = {T:g} K [µs]")
        ax.set_xlim(left=0)
    ax_c.set(ylabel="F(τ) [-]", ylim=(-0.02, 1.02),
             title="reflected KDE CDF (solid: total τ, dashed: longest interval)")
    ax_d.set(ylabel="f(τ) [µs⁻¹]", title="reflected KDE PDF (zeros removed, pooled over x and realizations)")
    _finish(fig, st, f"Fig. 7: residence time above T_ig = {T:g} K", path)
    return fig, (f"Fig. 7: reflected-KDE CDF (left) and PDF (right) of the total time above T_ig = {T:g} K (solid) and "
            "of the longest contiguous interval (dashed) per sigma, pooled over cells and realizations with zeros "
            "removed, with the fraction of (cell, realization) pairs ever above")


def convergence_probe(st: Study, path: Path) -> tuple[plt.Figure, str]:
    have_front = any("front_samples" in p for p in st.products)
    kinds = [("probe_samples", "fixed-point probe T_ps(x_h, t_h)")]
    if have_front:
        kinds.append(("front_samples", "front-following probe (peak within analysis.probe.front_window of own front)"))
    fig, axes = _figure(len(kinds), width=6.0)
    T = float(np.min(st.T_ig)) if st.T_ig.size else float("nan")
    for ax, (name, what) in zip(axes, kinds):
        drawn = False
        empty = []
        for i, p in enumerate(st.products):
            if name not in p:
                empty.append(f"σ = {st.sigma[i]:g}: {name} missing")
                continue
            s = np.asarray(p[name].values, float)
            s = s[np.isfinite(s)]
            if s.size == 0 or not np.isfinite(T):
                empty.append(f"σ = {st.sigma[i]:g}: no samples")
                continue
            k = np.cumsum(s > T)
            N = np.arange(1, s.size + 1)
            lo, hi = stats.wilson_interval(k, N)
            col = st.colors[i]
            ax.fill_between(N, lo, hi, color=col, alpha=0.12, lw=0, step="post")
            ax.step(N, lo, where="post", color=col, lw=0.6, ls=":")
            ax.step(N, hi, where="post", color=col, lw=0.6, ls=":")
            ax.step(N, k / N, where="post", color=col, lw=1.3,
                    label=f"{st.sig_label(i)}: {int(k[-1])}/{s.size} above")
            drawn = True
        if drawn:
            ax.legend(fontsize=7, loc="upper right", title="running estimate, Wilson 95 % band", title_fontsize=7)
        if empty:
            _note(ax, "\n".join(empty), y=0.6 if drawn else 0.5)
        ax.set(xlabel="number of realizations N", ylabel=f"P[T_ps > {T:g} K] [-]", ylim=(-0.02, 1.02),
               title=what)
        ax.grid(alpha=0.3)
    _finish(fig, st, f"Monte Carlo convergence of the probe exceedance, T_ig = {T:g} K", path)
    extra = " and the front-following probe" if have_front else ""
    return fig, (f"Convergence: running estimate of P[T_ps > {T:g} K] at the fixed probe{extra} vs the number of "
            "realizations (realization order) with Wilson 95 % bands, per sigma")


def _cv_errorbar(ax, st, name, color, marker, label, dx=0.0):
    """A per-sigma estimate ``name`` against CV_s with its ``_lo``/``_hi`` interval (linear axis); whether drawn."""
    y = st.across(name)
    if y is None or not _finite(y.values):
        return False
    y = y.values.astype(float)
    lo, hi = st.across(f"{name}_lo"), st.across(f"{name}_hi")
    yerr = None
    if lo is not None and hi is not None:
        yerr = [np.nan_to_num(np.clip(y - lo.values, 0, None)), np.nan_to_num(np.clip(hi.values - y, 0, None))]
    ax.errorbar(st.cv + dx, y, yerr=yerr, color=color, marker=marker, capsize=3, label=label)
    return True


def _event_cdfs(ax, st, name, scale):
    """Per sigma the KDE CDF of the events' ``name`` (runaway_time, runaway_depth), or the empirical CDF of the
    samples where there are fewer than two events; returns the notes of the sigma without events."""
    empty = []
    for i, p in enumerate(st.products):
        n = int(_val(p, f"{name}_n", 0))
        col = st.colors[i]
        if n == 0:
            empty.append(f"σ = {st.sigma[i]:g}: no runaway")
            continue
        g, c = p.get(f"{name}_grid"), p.get(f"{name}_cdf")
        label = f"{st.sig_label(i)}, {n} events"
        if g is not None and c is not None and _finite(c.values):
            ax.plot(g.values * scale, c.values, color=col, lw=1.3, label=label + " (KDE)")
        elif f"{name}_samples" in p:
            s = np.sort(p[f"{name}_samples"].values[np.isfinite(p[f"{name}_samples"].values)])
            ax.step(s * scale, np.arange(1, s.size + 1) / s.size, where="post", color=col, label=label + " (empirical)")
        q = p.get(f"{name}_quantile")
        if q is not None and np.isfinite(q.values[0]):
            ax.axvline(float(q.values[0]) * scale, color=col, ls=":", lw=0.8)
    if empty:
        _note(ax, "\n".join(empty), y=0.75)
    ax.set(ylabel="F [-]", ylim=(-0.02, 1.02))
    ax.grid(alpha=0.3)
    return empty


def fig8_runaway(st: Study, path: Path) -> tuple[plt.Figure, str]:
    """P[runaway] against CV_s with Wilson intervals, and the distributions of the runaway time and depth."""
    fig, (ax_p, ax_t, ax_d) = _figure(3, width=5.0)
    if _cv_errorbar(ax_p, st, "P_runaway", "C3", "o", "P[runaway], Wilson 95 % interval"):
        k, n_f, n_r = st.across("n_runaway"), st.across("n_failed"), st.across("n_realizations")
        if k is not None and n_r is not None:
            used = n_r.values.astype(int) - (n_f.values.astype(int) if n_f is not None else 0)
            for c, kk, nn, y in zip(st.cv, k.values.astype(int), used, st.across("P_runaway").values):
                ax_p.annotate(f"{kk}/{nn}", (c, y), textcoords="offset points", xytext=(4, 6), fontsize=7)
        ax_p.legend(fontsize=8)
    else:
        _note(ax_p, "not drawn: P_runaway is not in the products (hotspot.model: closure?)")
    _single_sigma_xlim(ax_p, st)
    ax_p.set(xlabel="CV_s = σ / mean α_s [-]", ylabel="P[runaway] [-]", ylim=(-0.02, 1.02),
             title="fraction of realizations (not failed) that ran away")
    ax_p.grid(alpha=0.3)
    _event_cdfs(ax_t, st, "runaway_time", UM)
    ax_t.set(xlabel="runaway time [µs]", title="runaway time (dotted: median)")
    ax_t.set_xlim(0, st.cfg.time.t_end * UM)  # the KDE's tail past t_end is the kernel's, not data
    _event_cdfs(ax_d, st, "runaway_depth", MM)
    ax_d.set(xlabel="depth below the first bed face [mm]", title="runaway depth (dotted: median)")
    ax_d.set_xlim(right=st.cfg.grid.length * MM)
    for ax in (ax_t, ax_d):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower right")
    _finish(fig, st, "Fig. 8: thermal runaway of the pore shells", path)
    return fig, ("Fig. 8: P[runaway] against CV_s with Wilson 95 % intervals (k/n of the realizations that did not "
                 "fail), and per sigma the CDF of the runaway time and of the runaway depth below the first bed face "
                 "(reflected KDE; empirical below two events)")


def fig9_material_residence(st: Study, path: Path) -> tuple[plt.Figure, str]:
    """Residence time above T_ig in the material frame (carried with the solid) against the Eulerian one."""
    fig, (ax_c, ax_f) = _figure(2, width=6.0)
    j = _pick_threshold(st.T_ig)
    T = st.T_ig[j] if j is not None else float("nan")
    drawn = False
    for i, p in enumerate(st.products):
        for name, ls, what in (("time_above", "-", "Eulerian (per cell)"),
                               ("time_above_material", "--", "material frame (along the solid)")):
            g, c = f"{name}_grid", f"{name}_cdf"
            if j is None or g not in p or c not in p:
                continue
            cdf = p[c].transpose("T_ig", "tau_point").values[j]
            if not _finite(cdf):
                continue
            ax_c.plot(p[g].transpose("T_ig", "tau_point").values[j] * UM, cdf, color=st.colors[i], ls=ls, lw=1.3,
                      label=f"{st.sig_label(i)}, {what}")
            drawn = True
    if not drawn:
        _note(ax_c, f"no samples: no time above {T:g} K, or no material-frame products")
    else:
        ax_c.legend(fontsize=6, loc="lower right")
    ax_c.set(xlabel=f"total time above T_ig = {T:g} K [µs]", ylabel="F(τ) [-]", ylim=(-0.02, 1.02),
             title="reflected KDE CDF of τ > 0 (solid: Eulerian, dashed: material frame)")
    ax_c.set_xlim(left=0)
    ax_c.grid(alpha=0.3)
    got = False
    for name, col, marker, dx, what in (("fraction_any_above", "C0", "o", -0.0005, "Eulerian"),
                                        ("fraction_any_above_material", "C1", "s", 0.0005, "material frame")):
        d = st.across(name)
        if d is None or j is None or "T_ig" not in d.dims:
            continue
        y = d.transpose("sigma", "T_ig").values[:, j]
        lo, hi = (st.across(f"{name}{s}") for s in ("_lo", "_hi"))
        yerr = None
        if lo is not None and hi is not None:
            yerr = [np.nan_to_num(np.clip(y - lo.transpose("sigma", "T_ig").values[:, j], 0, None)),
                    np.nan_to_num(np.clip(hi.transpose("sigma", "T_ig").values[:, j] - y, 0, None))]
        ax_f.errorbar(st.cv + dx, y, yerr=yerr, color=col, marker=marker, capsize=3, label=f"{what}, bootstrap 95 %")
        got = True
    if got:
        ax_f.legend(fontsize=8)
    else:
        _note(ax_f, "not drawn: fraction_any_above(_material) is not in the products")
    _single_sigma_xlim(ax_f, st)
    ax_f.set(xlabel="CV_s = σ / mean α_s [-]", ylabel="fraction of cells with τ > 0 [-]",
             title=f"cells whose T_ps (or whose solid's) exceeded {T:g} K")
    ax_f.grid(alpha=0.3)
    _finish(fig, st, f"Fig. 9: residence time above {T:g} K, material frame vs Eulerian", path)
    return fig, (f"Fig. 9: total time above T_ig = {T:g} K in the material frame (carried with the solid, dashed) "
                 "against the Eulerian cell accumulator (solid), reflected-KDE CDFs per sigma, and the fraction of "
                 "cells with any time above in both frames against CV_s")


#: (file name, the function that draws it), in the order of figure_names.FIGURES
_MAKERS = tuple(zip(FIGURES, (fig3_profiles, fig4_means, fig5_fields, fig6_probe, fig7_residence, convergence_probe),
                    strict=True))
#: (file name, the function, a product variable that calls for it): drawn when the config asks for the figure
#: (names.study_figures) or the products hold the variable
_OPTIONAL_MAKERS = ((RUNAWAY_FIGURES[0], fig8_runaway, "P_runaway"),
                    (MATERIAL_FIGURES[0], fig9_material_residence, "time_above_material_cdf"))


def _makers(st: Study):
    """The figures of a study: every one of _MAKERS, then the optional ones its config or its data call for."""
    try:
        wanted = study_figures(st.cfg)
    except AttributeError:  # a config object without the keys: the data decide
        wanted = ()
    extra = tuple((name, maker) for name, maker, var in _OPTIONAL_MAKERS
                  if name in wanted or all(var in p for p in st.products))
    return _MAKERS + extra


def _placeholder(st: Study, path: Path, what: str, err: str):
    fig, (ax,) = _figure(1, width=8.0)
    ax.axis("off")
    _note(ax, f"{what} could not be drawn:\n{err}")
    _finish(fig, st, what, path)
    plt.close(fig)


def open_study(cfg, summary_path, product_paths) -> Study:
    """The figure set of a summary and its per-sigma products (files); InputError if they do not form one."""
    summary = _open(summary_path)
    products = [_open(f) for f in product_paths]
    if not products:
        raise InputError("no product files given")
    try:
        return Study(cfg, summary, products, summary_path, list(product_paths))
    except (ValueError, TypeError, KeyError, IndexError) as e:  # malformed coordinates or attributes
        raise InputError(f"{summary_path} and the products do not form a hotspots figure set: "
                         f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}") from None


def make_figures(cfg, summary_path, product_paths, out_dir) -> list[Path]:
    """Write the PNG figures and ``captions.txt`` into ``out_dir``; return the files written.

    Raises :class:`InputError` (a :class:`~pipeline.errors.BadInput`) before anything is written when an input
    cannot be read or is not a hotspots product/summary, BadInput when out_dir cannot be created or written,
    and :class:`~pipeline.errors.IncompleteOutput` after writing everything when a figure failed unexpectedly
    (a placeholder PNG says so, the other figures are drawn).
    """
    out = Path(out_dir)
    st = open_study(cfg, summary_path, product_paths)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"{out}: cannot create the output folder: {e.strerror}") from None
    failures = []
    captions = []
    written = []
    makers = _makers(st)
    for fname, maker in makers:
        path = out / fname
        try:
            fig, cap = maker(st, path)
            plt.close(fig)
        except Exception as e:  # a bug or an unforeseen degenerate input: keep the other figures
            plt.close("all")
            msg = f"{type(e).__name__}: {e}".splitlines()[0]
            failures.append((f"{fname}: {msg}", traceback.format_exc()))
            _placeholder(st, path, fname, msg)
            cap = f"{fname}: not drawn ({msg})"
        written.append(path)
        captions.append(f"{fname}: {cap} [{st.label}; {st.footer}]")
    try:
        (out / "captions.txt").write_text("\n".join(c.replace("\n", " ") for c in captions) + "\n", encoding="utf-8")
    except OSError as e:
        raise BadInput(f"{out / 'captions.txt'}: {e.strerror}") from None
    written.append(out / "captions.txt")
    print(f"[hotspots] figures: {len(makers)} PNG files and captions.txt -> {out}", file=sys.stderr)
    if failures:
        raise IncompleteOutput(failures)
    return written
