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


def _exceedance_panels(fig):
    """{estimator variable: its axes} of Fig. 6, by panel title."""
    titles = {"fixed probe: empirical": "probe_exceedance", "front-following probe: empirical": "front_exceedance",
              "pooled space-time": "pooled_exceedance", "fixed probe: 1 − F_KDE": "probe_kde_exceedance"}
    out = {}
    for ax in fig.axes:
        for start, name in titles.items():
            if ax.get_title().startswith(start):
                out[name] = ax
    assert set(out) == set(titles.values()), [ax.get_title() for ax in fig.axes]
    return out


def _never_below_the_axis(ax):
    """No line, marker or bar of ``ax`` reaches below the bottom of its (log) y axis."""
    bottom = ax.get_ylim()[0]
    assert bottom > 0
    for line in ax.lines:
        y = np.asarray(line.get_ydata(), float)
        assert not np.any(y[np.isfinite(y)] < bottom), (ax.get_title(), y, bottom)
    for coll in ax.collections:
        for seg in coll.get_segments():
            assert np.all(np.asarray(seg)[:, 1] >= bottom), (ax.get_title(), seg, bottom)


def test_fig6_draws_the_probe_kdes_and_the_exceedance_per_threshold(loaded, tmp_path):
    """One panel per estimator: per threshold a line through the product's positive estimates; an estimate of
    0 of n is a downward caret at the Wilson upper bound z^2 / (n + z^2) (closed form for k = 0), never a bar
    down to a floor; nothing is drawn below the axis, whose bottom is a decade below the smallest positive
    empirical value (not a fixed 1e-8)."""
    st, s, prods = loaded
    fig, caption = _draw(figures.fig6_probe, st, tmp_path)
    ax_c = fig.axes[0]
    for p in prods:
        assert _has_line(ax_c, p.probe_T_grid.values, p.probe_cdf.values)
        assert _has_line(ax_c, p.front_T_grid.values, p.front_cdf.values)
    panels = _exceedance_panels(fig)
    z2 = 1.959963984540054 ** 2
    carets = 0
    smallest = np.inf
    for name, ax in panels.items():
        _never_below_the_axis(ax)
        y = s[name].transpose("sigma", "T_ig").values
        bottom = ax.get_ylim()[0]
        if name != "probe_kde_exceedance":
            lo = s[f"{name}_lo"].values
            smallest = min(smallest, y[y > 0].min(), lo[lo > 0].min() if np.any(lo > 0) else np.inf)
        for j in range(y.shape[1]):  # joined where positive (on the axis); zeros are not on the line
            shown = np.where(y[:, j] >= bottom, y[:, j], np.nan)
            if np.isfinite(shown).any():
                assert _has_ydata(ax, shown), (name, j)
        if name in ("probe_exceedance", "front_exceedance"):
            assert np.any(y > 0) and np.any(y == 0), name  # the study has both at T_ig = 400 ... 700 K
            n = s[name.split("_")[0] + "_n"].values.astype(float)
            drawn = [ln for ln in ax.lines if ln.get_marker() == figures.CARET]
            for j in range(y.shape[1]):
                zero = y[:, j] == 0
                if zero.any():
                    want = z2 / (n[zero] + z2)
                    assert any(_same(ln.get_ydata(), want) for ln in drawn), (name, j, want)
                    carets += 1
            for ln in drawn:  # carets only at empty estimates
                assert np.all(np.isin(np.round(ln.get_ydata(), 12), np.round(z2 / (n + z2), 12))), name
    assert carets >= 2
    for ax in panels.values():  # a decade below the smallest positive estimate or lower bound, whatever it is
        assert smallest / 100 < ax.get_ylim()[0] <= smallest / 10, (ax.get_ylim(), smallest)
    assert "downward caret" in caption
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
    figures.make_figures(st.cfg, summary, paths, out)
    check_outputs(out)
    assert "Traceback" not in capsys.readouterr().err


def test_missing_front_and_mixed_degeneracy(loaded, tmp_path):
    """No front-following probe at all; one sigma fully degenerate next to a normal one."""
    st, s, prods = loaded
    ps = [_degenerate(prods[0], front=False), prods[1].drop_vars([v for v in prods[1].data_vars if v.startswith("front_")])]
    summary, paths = _write(tmp_path, ps, s.drop_vars([v for v in s.data_vars if v.startswith("front_")]))
    out = tmp_path / "figs"
    figures.make_figures(st.cfg, summary, paths, out)
    check_outputs(out)


def _figures_cli(cfg, tmp_path, summary, products, out):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(cfg.to_yaml())
    return main(["figures", str(cfg_file), "--out-dir", str(out), "--summary", str(summary), *map(str, products)])


def test_unreadable_inputs(study, tmp_path, capsys):
    """The library raises InputError (bad input); the CLI prints one line and exits 2; nothing is written."""
    cfg, summary, products = study
    bad = tmp_path / "bad.nc"
    bad.write_text("not a netcdf file")
    out = tmp_path / "figs"
    with pytest.raises(figures.InputError, match="cannot read as NetCDF"):
        figures.make_figures(cfg, summary, [str(bad)], out)
    capsys.readouterr()
    assert _figures_cli(cfg, tmp_path, summary, [bad], out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "bad.nc: cannot read as NetCDF" in err[0]
    assert _figures_cli(cfg, tmp_path, bad, products, out) == 2
    # a NetCDF file that is not a product
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("q", np.arange(3.0))}).to_netcdf(other)
    capsys.readouterr()
    assert _figures_cli(cfg, tmp_path, summary, [other], out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {other}: not a hotspots product (no sigma coordinate)"]
    assert not out.exists()


def test_a_failing_figure_is_exit_1_and_the_others_are_drawn(study, tmp_path, capsys, monkeypatch):
    """A figure that raises: the library draws a placeholder and the other figures, writes the captions, then
    raises IncompleteOutput; the CLI prints the error line and its traceback and exits 1."""
    cfg, summary, products = study

    def boom(st, path):
        raise RuntimeError("boom")

    makers = tuple((name, boom if name == "fig6_probe.png" else maker) for name, maker in figures._MAKERS)
    monkeypatch.setattr(figures, "_MAKERS", makers)
    out = tmp_path / "figs"
    assert _figures_cli(cfg, tmp_path, summary, products, out) == 1
    err = capsys.readouterr().err
    assert "error: fig6_probe.png: RuntimeError: boom" in err.splitlines() and "Traceback" in err
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE, name
    caps = (out / "captions.txt").read_text(encoding="utf-8")
    assert "fig6_probe.png: fig6_probe.png: not drawn (RuntimeError: boom)" in caps


def test_provenance_in_every_file_and_in_the_figure_footer(study, loaded, tmp_path):
    """The chunk, product and summary files the verbs wrote carry the commit of this checkout (git rev-parse
    HEAD, when the tests run inside one), the library versions and the CPU; the figure footers say the same."""
    import importlib.metadata
    import subprocess

    from pipeline.perf.machine import cpu_model
    from pipeline.provenance import provenance_line

    cfg, summary, products = study
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    files = [summary, *products, *sorted(Path(summary).parent.glob("chunk_*.nc"))]
    assert len(files) >= 5
    for f in files:
        a = xr.open_dataset(f).attrs
        if head.returncode == 0:
            assert a["code_commit"] == head.stdout.strip(), f
            assert a["code_tree"] in ("clean", "modified"), f
        else:
            assert a["code_commit"] == "unknown"
        versions = a["software_versions"]
        for lib in ("numpy", "numba", "xarray", "netCDF4", "snakemake"):
            assert f"{lib} {importlib.metadata.version(lib)}" in versions, (f, lib)
        assert a["host_cpu"] == cpu_model()
    st = loaded[0]
    fig, _ = _draw(figures.fig4_means, st, tmp_path)
    text = " ".join(t.get_text().replace("\n", " ") for t in fig.texts)
    assert f"code {xr.open_dataset(summary).attrs['code_commit']} (" in text
    assert f"numba {importlib.metadata.version('numba')}" in text and f"CPU {cpu_model()}" in text
    assert provenance_line(xr.open_dataset(summary).attrs) in st.footer
    plt.close(fig)
