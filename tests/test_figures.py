"""Figures from synthetic products: every PNG is written and valid, captions name the preset, degenerate
inputs (zero exceedances, all-NaN KDEs, zero rates, one sigma, missing variables) never stop the figures,
and unreadable inputs give exit code 2."""
import numpy as np
import xarray as xr

from pipeline import stats
from pipeline.config import config_from_dict
from pipeline.figures import FIGURES, make_figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
T_IG = np.array([600.0, 650.0, 700.0, 750.0])
NX, NT, NR = 40, 21, 30
L, T_END = 0.016, 34e-6
SUMMARY_EXCLUDE_DIMS = {"x", "t", "T_point", "tau_point", "realization_ok", "offset", "failed"}


def _cfg(sigmas, preset="paper", study="figtest"):
    return config_from_dict({
        "study": study, "preset": preset,
        "grid": {"length": L, "cells": NX},
        "time": {"t_end": T_END, "output_interval": T_END / (NT - 1)},
        "porosity": {"sigma": list(sigmas)},
        "monte_carlo": {"realizations": NR, "chunk_size": NR},
    })


def _kde(samples, prefix, degenerate):
    s = np.asarray(samples, float)
    s = s[np.isfinite(s)]
    n = s.size
    k = np.array([(s > T).sum() for T in T_IG])
    lo, hi = stats.wilson_interval(k, np.full_like(k, max(n, 1)))
    if degenerate or n < 2:
        grid = pdf = cdf = np.full(100, np.nan)
        kde_ex = np.full(T_IG.size, np.nan)
    else:
        grid = stats.kde_grid(s, 100)
        pdf, cdf = stats.kde_pdf_cdf(s, grid)
        kde_ex = 1.0 - stats.kde_pdf_cdf(s, T_IG)[1]
    return {
        f"{prefix}_exceedance": ("T_ig", k / max(n, 1)),
        f"{prefix}_exceedance_lo": ("T_ig", lo),
        f"{prefix}_exceedance_hi": ("T_ig", hi),
        f"{prefix}_kde_exceedance": ("T_ig", kde_ex),
        f"{prefix}_T_grid": ("T_point", grid),
        f"{prefix}_pdf": ("T_point", pdf),
        f"{prefix}_cdf": ("T_point", cdf),
        f"{prefix}_n": ((), n),
    }


def _residence(rng, name, sigma, degenerate):
    grid = np.full((T_IG.size, 100), np.nan)
    pdf, cdf = grid.copy(), grid.copy()
    count = np.zeros(T_IG.size, dtype=np.int64)
    if not degenerate:
        for j in range(T_IG.size):
            v = rng.gamma(2.0, 1e-7 * (1 + 20 * sigma), size=max(5, int(400 * sigma) - 20 * j))
            count[j] = v.size
            grid[j] = stats.kde_grid(v, 100, positive=True)
            pdf[j], cdf[j] = stats.reflected_kde_pdf_cdf(v, grid[j])
    return {f"{name}_grid": (("T_ig", "tau_point"), grid), f"{name}_pdf": (("T_ig", "tau_point"), pdf),
            f"{name}_cdf": (("T_ig", "tau_point"), cdf), f"{name}_n": ("T_ig", count)}


def product(sigma, index, preset="paper", study="figtest", degenerate=False, front=True, example=True, seed=0):
    """A small dataset with the per-sigma product schema (pipeline/reduce.py)."""
    rng = np.random.default_rng(seed + index)
    x = (np.arange(NX) + 0.5) * L / NX
    t = np.linspace(0.0, T_END, NT)
    xf = 360.0 * t  # front position
    X, Tm = np.meshgrid(x, t, indexing="ij")
    step = 0.5 * (1 - np.tanh((X - xf[None, :]) / (L / NX)))
    mean_alpha = 0.8 + 0.12 * step
    mean_T = 300 + 60 * step + (120 + 2000 * sigma) * np.exp(-(((X - xf) / (L / NX)) ** 2))
    rate = 5e19 * np.exp(-2.65e4 / mean_T)
    rate[:, 0] = 0.0
    if degenerate:
        rate[:] = 0.0
    ex_alpha = mean_alpha + sigma * rng.standard_normal(mean_alpha.shape)
    ex_T = mean_T + 30 * sigma * rng.standard_normal(mean_T.shape)
    if degenerate:
        probe = np.full(NR, 330.0)  # identical samples: a zero-width KDE
        front_s = np.full(NR, np.nan)  # no realization found its own front
    else:
        probe = rng.normal(330 + 3000 * sigma, 15 + 1500 * sigma, NR)
        front_s = rng.normal(450 + 3000 * sigma, 20 + 1000 * sigma, NR)
        front_s[::7] = np.nan
    pooled = 0.0 if degenerate else 1e-5 * np.exp(100 * sigma) * np.exp(-(T_IG - 600) / 40)
    pooled = pooled * np.ones(T_IG.size)
    frac = 0.0 if degenerate else 0.01 * np.exp(60 * sigma) * np.exp(-(T_IG - 600) / 60)
    frac = frac * np.ones(T_IG.size)
    data = {
        "mean_T_ps": (("x", "t"), mean_T), "mean_rate": (("x", "t"), rate), "mean_alpha_s": (("x", "t"), mean_alpha),
        "probe_samples": ("realization_ok", probe),
        "pooled_exceedance": ("T_ig", pooled), "pooled_exceedance_lo": ("T_ig", 0.5 * pooled),
        "pooled_exceedance_hi": ("T_ig", 2 * pooled),
        "fraction_any_above": ("T_ig", frac), "fraction_any_above_lo": ("T_ig", 0.8 * frac),
        "fraction_any_above_hi": ("T_ig", 1.2 * frac),
        "mean_T_ps_spacetime": ((), float(mean_T[2:].mean())), "mean_T_ps_spacetime_lo": ((), float(mean_T[2:].mean()) - 1),
        "mean_T_ps_spacetime_hi": ((), float(mean_T[2:].mean()) + 1),
        "mean_rate_spacetime": ((), float(rate[2:].mean())), "mean_rate_spacetime_lo": ((), 0.5 * float(rate[2:].mean())),
        "mean_rate_spacetime_hi": ((), 2 * float(rate[2:].mean())),
        "energy_budget": ((), 1800.0), "E_hs_max": ((), 9000.0), "energy_budget_exceeded": ((), np.int8(1)),
        "n_realizations": ((), NR), "n_failed": ((), 0),
        "CV_s": ((), sigma / 0.8), "CV_g": ((), sigma / 0.2),
        "x_h": ((), x[NX // 2]), "t_h": ((), t[NT // 2]), "alpha_s_compacted": ((), 0.92),
    }
    data.update(_kde(probe, "probe", degenerate))
    if front:
        data.update(_kde(front_s, "front", degenerate))
        data["front_samples"] = ("realization_ok", front_s)
    data.update(_residence(rng, "time_above", sigma, degenerate))
    data.update(_residence(rng, "longest_above", sigma, degenerate))
    if example:
        data["example_alpha_s"] = (("x", "t"), ex_alpha)
        data["example_T_ps"] = (("x", "t"), ex_T)
    coords = {"x": x, "t": t, "T_ig": T_IG, "sigma": ((), sigma), "sigma_index": ((), index)}
    return xr.Dataset(data, coords=coords, attrs={"preset": preset, "study": study, "title": "synthetic"})


def summary_of(products, preset="paper", study="figtest"):
    parts = [p[[v for v in p.data_vars if not (set(p[v].dims) & SUMMARY_EXCLUDE_DIMS)]] for p in products]
    s = xr.concat(parts, dim="sigma", coords="minimal", compat="override", join="override")
    s = s.drop_vars("sigma_index", errors="ignore")
    s.attrs = {"preset": preset, "study": study}
    return s


def write_inputs(tmp_path, products, summary=None):
    paths = []
    for i, p in enumerate(products):
        f = tmp_path / f"prod_{i}.nc"
        p.to_netcdf(f)
        paths.append(str(f))
    s = tmp_path / "summary.nc"
    (summary if summary is not None else summary_of(products, products[0].attrs["preset"],
                                                    products[0].attrs["study"])).to_netcdf(s)
    return str(s), paths


def check_outputs(out, preset="paper"):
    for name in FIGURES:
        f = out / name
        assert f.exists(), name
        blob = f.read_bytes()
        assert blob[:8] == PNG_SIGNATURE, name
        assert len(blob) > 10_000, f"{name} is suspiciously small ({len(blob)} bytes)"
    lines = (out / "captions.txt").read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(FIGURES)
    for name, line in zip(FIGURES, lines):
        assert line.startswith(name + ":")
        assert f"preset {preset}" in line
        assert "not drawn" not in line


def test_five_sigmas(tmp_path):
    sig = [0.01, 0.02, 0.03, 0.04, 0.05]
    prods = [product(s, i) for i, s in enumerate(sig)]
    prods[0]["probe_exceedance"][:] = 0.0  # zeros on the log axis
    summary, paths = write_inputs(tmp_path, prods)
    out = tmp_path / "figs"
    assert make_figures(_cfg(sig), summary, paths, out) == 0
    check_outputs(out)
    caps = (out / "captions.txt").read_text(encoding="utf-8")
    assert "sigma = 0.03" in caps  # Fig. 5 picks CV_s = 0.0375
    assert "study figtest" in caps


def test_degenerate_single_sigma(tmp_path, capsys):
    """One sigma, no exceedances, all-NaN KDEs, zero rates, no front samples, no example realization."""
    prods = [product(0.01, 0, preset="physical", degenerate=True, example=False)]
    summary, paths = write_inputs(tmp_path, prods)
    out = tmp_path / "figs"
    assert make_figures(_cfg([0.01], preset="physical"), summary, paths, out) == 0
    check_outputs(out, preset="physical")
    assert "Traceback" not in capsys.readouterr().err


def test_missing_front_and_mixed_degeneracy(tmp_path):
    """No front-following probe at all; one sigma fully degenerate next to a normal one."""
    prods = [product(0.01, 0, degenerate=True, front=False), product(0.05, 1, front=False)]
    summary, paths = write_inputs(tmp_path, prods)
    out = tmp_path / "figs"
    assert make_figures(_cfg([0.01, 0.05]), summary, paths, out) == 0
    check_outputs(out)


def test_unreadable_inputs(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("not a netcdf file")
    prods = [product(0.01, 0)]
    summary, paths = write_inputs(tmp_path, prods)
    out = tmp_path / "figs"
    assert make_figures(_cfg([0.01]), summary, [str(bad)], out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert make_figures(_cfg([0.01]), str(bad), paths, out) == 2
    # a NetCDF file that is not a product
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("q", np.arange(3.0))}).to_netcdf(other)
    assert make_figures(_cfg([0.01]), summary, [str(other)], out) == 2
    assert not (out / "captions.txt").exists()


def test_cli_figures(tmp_path):
    from pipeline.cli import main

    sig = [0.01, 0.05]
    prods = [product(s, i) for i, s in enumerate(sig)]
    summary, paths = write_inputs(tmp_path, prods)
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(f"study: figtest\npreset: paper\nporosity: {{sigma: {sig}}}\n"
                        f"grid: {{length: {L}, cells: {NX}}}\nmonte_carlo: {{realizations: {NR}, chunk_size: {NR}}}\n")
    out = tmp_path / "cli_figs"
    assert main(["figures", str(cfg_file), "--out-dir", str(out), "--summary", summary, *paths]) == 0
    check_outputs(out)
