"""Figures from the real products of a tiny study (run-chunk -> reduce -> summarize through the CLI): the data
on each figure's axes are the product variables; every PNG is written and captioned with its preset;
degenerate inputs (zero rates, all-NaN KDEs, no front or example realization, one sigma) derived from those
products never stop the figures; unreadable inputs give exit code 2."""
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr

from pipeline.figures import paper as figures
from pipeline.cli import main
from pipeline.config import load_config
from pipeline.workflow import FIGURES

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
# the quick study, 16 realizations per sigma in two chunks; T_ig = 400 K so that the probe has exceedances
SETS = ["study=figtest", "monte_carlo.realizations=16", "monte_carlo.chunk_size=8", "time.output_interval=2.0e-6",
        "analysis.probe.t=20.0e-6", "analysis.T_ig=[400.0, 600.0, 650.0, 700.0]"]
ARGS = [str(QUICK)] + [a for s in SETS for a in ("-s", s)]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MM, UM = 1e3, 1e6


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """(config, summary path, product paths) of the tiny study, made by the real verbs."""
    d = tmp_path_factory.mktemp("figstudy")
    cfg = load_config(QUICK, SETS)
    products = []
    for s in range(len(cfg.porosity.sigma)):
        chunks = []
        for c in range(cfg.n_chunks()):
            chunks.append(str(d / f"chunk_{s}_{c}.nc"))
            assert main(["run-chunk", *ARGS, "--sigma-index", str(s), "--chunk", str(c), "-o", chunks[-1]]) == 0
        products.append(str(d / f"sigma_{s}.nc"))
        assert main(["reduce", *ARGS, "--sigma-index", str(s), "-o", products[-1], *chunks]) == 0
    summary = str(d / "summary.nc")
    assert main(["summarize", *ARGS, "-o", summary, *products]) == 0
    return cfg, summary, products


@pytest.fixture(scope="module")
def loaded(study):
    cfg, summary, products = study
    return figures.open_study(cfg, summary, products), xr.load_dataset(summary), [xr.load_dataset(p) for p in products]


def _same(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _has_line(ax, x, y):
    """Some line on ``ax`` draws exactly the points (x, y)."""
    return any(_same(line.get_xdata(), x) and _same(line.get_ydata(), y) for line in ax.lines)


def _has_ydata(ax, y):
    return any(_same(line.get_ydata(), y) for line in ax.lines)


def _draw(maker, st, tmp_path):
    fig, caption = maker(st, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG_SIGNATURE
    return fig, caption


def test_fig3_draws_the_example_realization_at_the_last_frame(loaded, tmp_path):
    st, _, prods = loaded
    fig, _ = _draw(figures.fig3_profiles, st, tmp_path)
    ax_a, ax_T = fig.axes[:2]
    for p in prods:
        x = p.x.values * MM
        assert _has_line(ax_a, x, p.example_alpha_s.transpose("x", "t").values[:, -1])
        assert _has_line(ax_T, x, p.example_T_ps.transpose("x", "t").values[:, -1])
    plt.close(fig)


def test_fig4_draws_the_space_time_means_against_cv(loaded, tmp_path):
    st, s, prods = loaded
    fig, _ = _draw(figures.fig4_means, st, tmp_path)
    ax_r, ax_T, ax_Ts = fig.axes[:3]
    cv = s.CV_s.values
    assert np.all(s.mean_rate_spacetime.values > 0)
    assert _has_line(ax_r, cv, s.mean_rate_spacetime.values)
    assert _has_line(ax_Ts, cv, s.mean_T_ps_spacetime.values)
    for p in prods:  # <T_ps>_s(x) at the middle output time
        m = p.mean_T_ps.transpose("x", "t").values
        assert _has_line(ax_T, p.x.values * MM, m[:, m.shape[1] // 2])
    plt.close(fig)


def test_fig5_maps_the_mean_fields_of_the_sigma_nearest_the_papers_cv(loaded, tmp_path):
    st, s, prods = loaded
    fig, caption = _draw(figures.fig5_fields, st, tmp_path)
    i = int(np.argmin(np.abs(s.CV_s.values - figures.FIG5_CV)))
    assert f"sigma = {float(prods[i].sigma):g}" in caption
    z = prods[i].mean_T_ps.transpose("x", "t").values.T  # (t, x)
    mesh = fig.axes[1].collections[0]
    drawn = np.ma.filled(np.ma.asarray(mesh.get_array(), float), np.nan).reshape(z.shape)
    assert _same(drawn, z)
    plt.close(fig)


def test_fig6_draws_the_probe_kdes_and_the_exceedance_per_threshold(loaded, tmp_path):
    st, s, prods = loaded
    fig, _ = _draw(figures.fig6_probe, st, tmp_path)
    ax_c, ax_p = fig.axes[:2]
    for p in prods:
        assert _has_line(ax_c, p.probe_T_grid.values, p.probe_cdf.values)
        assert _has_line(ax_c, p.front_T_grid.values, p.front_cdf.values)
    for name in ("probe_exceedance", "pooled_exceedance"):
        y = s[name].transpose("sigma", "T_ig").values
        assert np.any(y > 0), name
        for j in range(y.shape[1]):  # joined where positive; zeros are markers at the floor, not on the line
            assert _has_ydata(ax_p, np.where(y[:, j] > 0, y[:, j], np.nan)), (name, j)
    plt.close(fig)


def test_fig7_draws_the_residence_time_kdes_at_650_K(loaded, tmp_path):
    st, _, prods = loaded
    fig, caption = _draw(figures.fig7_residence, st, tmp_path)
    j = int(np.flatnonzero(prods[0].T_ig.values == 650.0)[0])
    assert "T_ig = 650 K" in caption
    ax_c, ax_d = fig.axes[:2]
    drawn = 0
    for p in prods:
        for name in ("time_above", "longest_above"):
            grid = p[f"{name}_grid"].transpose("T_ig", "tau_point").values[j] * UM
            cdf = p[f"{name}_cdf"].transpose("T_ig", "tau_point").values[j]
            if np.isfinite(cdf).any():
                assert _has_line(ax_c, grid, cdf), name
                assert _has_line(ax_d, grid, p[f"{name}_pdf"].transpose("T_ig", "tau_point").values[j] / UM), name
                drawn += 1
    assert drawn >= 2  # sigma = 0.05 has residence times above 650 K
    plt.close(fig)


def test_convergence_plot_ends_at_the_products_probe_exceedance(loaded, tmp_path):
    """The running fraction of probe samples above the lowest T_ig ends at the product's probe_exceedance."""
    st, _, prods = loaded
    fig, _ = _draw(figures.convergence_probe, st, tmp_path)
    ax = fig.axes[0]
    assert any(float(p.probe_exceedance[0]) > 0 for p in prods)
    for p in prods:
        n = int(p.probe_n)
        N = np.arange(1, n + 1)
        running = [line.get_ydata() for line in ax.lines if len(line.get_ydata()) == n
                   and set(np.diff(np.round(np.asarray(line.get_ydata()) * N)).tolist()) <= {0.0, 1.0}
                   and line.get_ydata()[-1] == float(p.probe_exceedance[0])]
        assert running, float(p.sigma)
    plt.close(fig)


def check_outputs(out, preset="paper"):
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE, name
    lines = (out / "captions.txt").read_text(encoding="utf-8").splitlines()
    assert [line.split(":")[0] for line in lines] == list(FIGURES)
    for line in lines:
        assert f"preset {preset}" in line and "study figtest" in line
        assert "not drawn" not in line


def test_cli_figures_from_the_study(study, tmp_path):
    cfg, summary, products = study
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(cfg.to_yaml())
    out = tmp_path / "figs"
    assert main(["figures", str(cfg_file), "--out-dir", str(out), "--summary", summary, *products]) == 0
    check_outputs(out)
    caps = (out / "captions.txt").read_text(encoding="utf-8")
    assert "Fig. 3" in caps.splitlines()[0] and "Convergence" in caps.splitlines()[-1]


def _degenerate(p, front=True, example=True):
    """The product with zero rates, all-NaN KDEs and no exceedances; without front or example variables."""
    p = p.copy(deep=True)
    for v in list(p.data_vars):
        if v.endswith(("_pdf", "_cdf")):
            p[v] = xr.full_like(p[v], np.nan)
        if v.endswith("exceedance") or v in ("mean_rate", "fraction_any_above", "mean_rate_spacetime"):
            p[v] = xr.zeros_like(p[v])
    drop = [v for v in p.data_vars if (not front and v.startswith("front_")) or (not example and v.startswith("example_"))]
    return p.drop_vars(drop)


def _write(tmp_path, products, summary):
    paths = []
    for i, p in enumerate(products):
        paths.append(str(tmp_path / f"prod_{i}.nc"))
        p.to_netcdf(paths[-1])
    summary.to_netcdf(tmp_path / "summary.nc")
    return str(tmp_path / "summary.nc"), paths


def test_degenerate_single_sigma(loaded, tmp_path, capsys):
    """One sigma, no exceedances, all-NaN KDEs, zero rates, no front samples, no example realization."""
    st, s, prods = loaded
    p = _degenerate(prods[0], front=False, example=False)
    summary, paths = _write(tmp_path, [p], _degenerate(s.isel(sigma=[0])))
    out = tmp_path / "figs"
    assert figures.make_figures(st.cfg, summary, paths, out) == 0
    check_outputs(out)
    assert "Traceback" not in capsys.readouterr().err


def test_missing_front_and_mixed_degeneracy(loaded, tmp_path):
    """No front-following probe at all; one sigma fully degenerate next to a normal one."""
    st, s, prods = loaded
    ps = [_degenerate(prods[0], front=False), prods[1].drop_vars([v for v in prods[1].data_vars if v.startswith("front_")])]
    summary, paths = _write(tmp_path, ps, s.drop_vars([v for v in s.data_vars if v.startswith("front_")]))
    out = tmp_path / "figs"
    assert figures.make_figures(st.cfg, summary, paths, out) == 0
    check_outputs(out)


def test_unreadable_inputs(study, tmp_path, capsys):
    cfg, summary, products = study
    bad = tmp_path / "bad.nc"
    bad.write_text("not a netcdf file")
    out = tmp_path / "figs"
    assert figures.make_figures(cfg, summary, [str(bad)], out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert figures.make_figures(cfg, str(bad), products, out) == 2
    # a NetCDF file that is not a product
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("q", np.arange(3.0))}).to_netcdf(other)
    assert figures.make_figures(cfg, summary, [str(other)], out) == 2
    assert not (out / "captions.txt").exists()
