"""One owner per rule: the probe frame, the pooled exceedance, the front-following probe, the undisturbed
bed, the frame count of the cost model, the version (physics.md 4.4.1, 6.4, 11; design.md 3)."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import load_config

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"


def test_probe_frame_is_the_frame_at_or_below_the_probe_time():
    """0.07 us frames: 5 x 7e-8 rounds above 3.5e-7, so without the tolerance the probe would fall a frame
    short; a probe between frames takes the one below; every caller uses this one function."""
    from pipeline.run.parameters import output_times, probe_frame

    sets = ["time.output_interval=7.0e-8"]
    cfg = load_config(QUICK, sets + ["analysis.probe.t=3.5e-7"])
    t = output_times(cfg)
    assert t[5] > 3.5e-7  # the rounding the tolerance is for
    assert probe_frame(cfg) == 5
    assert probe_frame(load_config(QUICK, sets + ["analysis.probe.t=3.9e-7"])) == 5
    assert probe_frame(load_config(QUICK, sets + ["analysis.probe.t=4.2e-7"])) == 6


def test_pooled_exceedance_is_time_above_over_bed_time():
    """Two realizations, two cells, one threshold, closed form: (1 + 2) / (4 + 4) and (0 + 3) / (2 + 4);
    a definition dividing by t_end or averaging cells would give other numbers."""
    from pipeline.products.blocks import pooled_exceedance

    ta = np.array([[[1.0], [2.0]], [[0.0], [3.0]]])
    bt = np.array([[4.0, 4.0], [2.0, 4.0]])
    np.testing.assert_allclose(pooled_exceedance(ta, bt), [[3 / 8], [3 / 6]], rtol=1e-15)


def test_front_peak_counts_bed_material_only():
    """Profiles of 10 cells: injected material in cells 0-1, the front (first alpha_s below 0.85 from the
    first bed cell) at cell 5; the window +-1 cell. The hottest cell (cell 0) is injected material and
    outside the window; the peak is the hottest bed cell of 4..6."""
    from pipeline.products.front import front_peak

    alpha = np.array([0.95, 0.95, 0.9, 0.9, 0.9, 0.8, 0.8, 0.8, 0.8, 0.8])
    T = np.array([900.0, 800.0, 500.0, 550.0, 600.0, 610.0, 580.0, 300.0, 300.0, 300.0])
    inflow = np.array([1.0, 0.9, 0.2, 0, 0, 0, 0, 0, 0, 0])
    assert front_peak(alpha, T, inflow, 0.85, 1) == (5, 610.0)
    # the window reaching into injected material: cell 1 (800 K) is not bed
    alpha2 = np.array([0.95, 0.95, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8])
    assert front_peak(alpha2, T, inflow, 0.85, 1) == (2, 550.0)
    # no front: (-1, NaN)
    cell, peak = front_peak(np.full(10, 0.9), T, inflow, 0.85, 1)
    assert cell == -1 and np.isnan(peak)


def test_ensemble_front_level_is_halfway_to_the_ensemble_mean_compacted_value():
    """Two realizations of 6 cells, the first bed cell of the mean tracer at 2 (mean inflow 0.75, 0.5, 0.25,
    ...): the compacted value is the largest mean alpha_s from there, 0.94 (not 0.97, an injected cell), the
    level halfway from alpha_s0 = 0.8, 0.87. A rule taking one realization's own maximum (0.96 at cell 2) or
    the maximum over the injected cells gives another level; no bed left gives NaN."""
    from pipeline.products.front import ensemble_front_level

    alpha = np.array([[0.97, 0.97, 0.96, 0.9, 0.8, 0.8], [0.97, 0.95, 0.92, 0.86, 0.8, 0.8]])
    inflow = np.array([[1.0, 1.0, 0.5, 0, 0, 0], [0.5, 0.0, 0.0, 0, 0, 0]])
    start, compacted, level = ensemble_front_level(alpha.mean(axis=0), inflow.mean(axis=0), 0.8)
    assert start == 2 and compacted == pytest.approx(0.94) and level == pytest.approx(0.87)
    start, compacted, level = ensemble_front_level(alpha.mean(axis=0), np.ones(6), 0.8)
    assert start == 6 and np.isnan(compacted) and np.isnan(level)


def test_undisturbed_bed_is_the_right_state_of_a_riemann_problem():
    """The relaxation time, the Hugoniot's reference state and the cost model's sound speed read one state."""
    from pipeline.perf.cost import steps_per_realization
    from pipeline.run.parameters import reference_state, undisturbed_bed

    cfg = load_config(ROOT / "configs" / "verification" / "toro_test1.yaml")
    r = cfg.initial.right
    assert undisturbed_bed(cfg) == (r.alpha_s, r.p, r.rho_s, r.rho_g, r.u)
    assert reference_state(cfg) == (r.p, r.rho_s)
    s = cfg.materials.solid
    c_s = np.sqrt(s.gamma * (r.p + s.p_inf) / r.rho_s)
    speeds = [abs(b.velocity or 0.0) for b in (cfg.boundary.left, cfg.boundary.right)]
    assert steps_per_realization(cfg) == int(cfg.time.t_end * (max(speeds) + c_s) / (cfg.model.cfl * cfg.dx)) + 1
    q = load_config(QUICK)
    assert undisturbed_bed(q) == (q.porosity.mean, q.initial.p, q.materials.solid.rho, q.materials.gas.rho,
                                  q.initial.u)


def test_cost_counts_the_frames_a_run_saves():
    """t_end = 34 us, 0.3 us frames: 0, 0.3, ..., 33.9 and 34: 115 frames (the floor rule gave 114)."""
    from pipeline.perf.cost import _frames
    from pipeline.run.parameters import output_times

    cfg = load_config(QUICK, ["time.output_interval=0.3e-6"])
    assert _frames(cfg) == 115 == output_times(cfg).size


def test_version_is_pyprojects(monkeypatch):
    """The installed metadata, or, in a checkout that is not installed, pyproject.toml itself."""
    import importlib.metadata

    import pipeline

    want = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    assert pipeline._version() == want
