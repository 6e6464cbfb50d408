"""Exact per-step time integrals, output-schedule independence and the tracer of injected material
(physics.md 4.5, 5.2, 6.4).

- The accumulators T_ps_int, rate_int, bed_time are the rectangle rule with the step's end value:
  sum_n dt_n f(t_{n+1}) over the steps whose end state holds bed material in the cell.  Checked against
  frames recorded at every step end of the same run (output times = the step times, which the steps do
  not depend on), to round-off; the 0.2 us frame average, the old definition of mean_rate_spacetime,
  differs from it.
- The output times change no step: T_ps (and every field and accumulator) of the same realization are
  the same bits with output_interval 0.2 us and 0.05 us.
- inflow_fraction marks the material that entered through the piston face: for a uniform bed the
  injected cells at t_end number v_p t_end / dx within 2 cells.
"""
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.run.parameters import initial_state, solver_params
from pipeline.run.simulate import deterministic_dataset, sample_fields
from solver import state as S
from solver.integrate import integrate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.yaml"


def _paper(*overrides):
    return load_config(PAPER, overrides=list(overrides))


def _step_times(U0, prm, field_ids, T_ig, n_steps, t_far):
    """t_1..t_N of the run from U0: a run stopped after m steps (max_steps = m) records t_m as its
    failure time; the steps do not depend on the output times, so these are the steps of every run."""
    t = []
    for m in range(1, n_steps + 1):
        out = integrate(U0.copy(), np.array([0.0, t_far]), prm, field_ids, T_ig, max_steps=m)
        assert out["status"][0] == S.FAIL_DT and out["steps"][0] == m
        t.append(out["fail_time"][0])
    return np.array(t)


def test_accumulators_are_the_end_value_rectangle_rule_of_every_step():
    """rate_int, T_ps_int and bed_time against sum_n dt_n f(t_{n+1}) from frames at every step end, and
    the frame-sampled average (every 15th step, as at 0.2 us) differs from the exact one."""
    cfg = _paper("grid.cells=100")
    prm = solver_params(cfg)
    alpha, _ = sample_fields(cfg, 4, [7])  # sigma = 0.05: hot spots at the front
    U0 = initial_state(cfg, prm, alpha)
    T_ig = np.array([320.0, 400.0, 600.0])  # the front of the first 3 us crosses the lower two
    fid = [S.F_T_PS, S.F_RATE, S.F_INFLOW]
    n = 120
    t_steps = _step_times(U0, prm, fid, T_ig, n, 1e-3)
    times = np.concatenate([[0.0], t_steps])
    out = integrate(U0.copy(), times, prm, fid, T_ig)
    assert out["status"][0] == 0 and out["steps"][0] == n
    T_ps, rate, f = (out["frames"][q, :, :, 0] for q in range(3))  # (t, x)
    assert np.array_equal(times[1:], t_steps)
    dt = np.diff(times)[:, None]
    bed = f[1:] < S.BED_FRACTION
    assert (~bed).any() and bed.any()  # injected material entered: the bed rule is exercised
    exact = {"rate_int": (dt * rate[1:] * bed).sum(axis=0), "T_ps_int": (dt * T_ps[1:] * bed).sum(axis=0),
             "bed_time": (dt * bed).sum(axis=0)}
    for k, v in exact.items():
        np.testing.assert_allclose(out[k][:, 0], v, rtol=1e-12, atol=0, err_msg=k)
    # the residence accumulators and T_ps_max follow the same bed rule (injected material is never above)
    for q, thr in enumerate(T_ig):
        np.testing.assert_allclose(out["time_above"][q, :, 0], (dt * bed * (T_ps[1:] > thr)).sum(axis=0),
                                   rtol=1e-12, atol=0)
    assert np.array_equal(out["T_ps_max"][:, 0], np.where(f < S.BED_FRACTION, T_ps, 0.0).max(axis=0))
    assert (out["time_above"][1] > 0).any()
    # the old definition: the mean of the frames saved every 15 steps (0.2 us) over the bed
    bed_frames = f[15::15] < S.BED_FRACTION
    frame_mean = (rate[15::15] * bed_frames).sum() / bed_frames.sum()
    exact_mean = out["rate_int"][:, 0].sum() / out["bed_time"][:, 0].sum()
    assert out["rate_int"].max() > 0
    assert abs(frame_mean / exact_mean - 1) > 1e-2


def test_output_schedule_changes_no_bit():
    """Paper preset, sigma = 0.05: output_interval 0.2 us and 0.05 us give, at the common frame times, the
    same T_ps (at most 0.1 K apart is required; the steps are the same, so the bits are), and the same
    per-step accumulators."""
    runs = []
    for dt_out in (0.2e-6, 0.05e-6):
        cfg = _paper(f"time.output_interval={dt_out}", "output.fields=[alpha_s, p, T_ps, rate]")
        alpha, _ = sample_fields(cfg, 4, [3])
        runs.append(deterministic_dataset(cfg, alpha_s=alpha[:, 0]))
    a, b = runs
    b_common = b.sel(t=a.t.values, method="nearest")
    np.testing.assert_allclose(b_common.t.values, a.t.values, rtol=0, atol=1e-15)
    assert a.T_ps.max() > 600.0  # hot spots at the front
    assert float(np.abs(a.T_ps - b_common.T_ps.values).max()) <= 0.1
    for name in ("T_ps", "rate", "alpha_s", "p"):
        assert np.array_equal(a[name].values, b_common[name].values), name
    for name in ("time_above", "longest_above", "T_ps_max", "T_ps_time_integral", "rate_time_integral",
                 "bed_time", "steps"):
        assert np.array_equal(a[name].values, b[name].values), name


def test_injected_cells_of_a_uniform_bed():
    """Uniform bed: the cells holding injected material (inflow_fraction >= 0.5) at t_end number
    v_p t_end / dx within 2 cells, they form one block beside the piston, the tracer stays in [0, 1], and
    bed_time of a cell reached by the injected material is the time before it arrived."""
    cfg = _paper("porosity=null")
    ds = deterministic_dataset(cfg)
    f_end = ds.inflow_fraction.isel(t=-1).values
    injected = f_end >= S.BED_FRACTION
    expected = cfg.boundary.left.velocity * cfg.time.t_end / cfg.dx
    assert abs(injected.sum() - expected) <= 2
    k = injected.sum()
    assert injected[:k].all() and not injected[k:].any()
    assert f_end.min() >= -1e-12 and f_end.max() <= 1 + 1e-12
    t_end = cfg.time.t_end
    bt = ds.bed_time.values
    assert np.all(bt[k + 1:] == pytest.approx(t_end, rel=1e-12))  # bed material throughout
    assert np.all(bt[:k] < t_end) and np.all(np.diff(bt[:k]) > 0)  # reached later the farther from x = 0


def test_energy_budget_flag_needs_a_budget():
    """energy_budget_exceeded compares E_hs with u_p^2/2; without a piston the budget is 0 and the flag is
    never set, whatever heat was deposited."""
    from pipeline.run.netcdf import diagnostic_variables
    from pipeline.run.parameters import energy_budget

    def out(e_hs):
        z = np.zeros((4, 2))
        return {"totals0": z + 1.0, "totals1": z + 1.0, "boundary_flux": np.zeros((4, 2, 2)), "status": np.zeros(2),
                "fail_cell": np.zeros(2), "fail_time": np.zeros(2), "steps": np.zeros(2),
                "energy_reset_skips": np.zeros(2), "E_hs_max": np.asarray(e_hs, float)}

    piston = _paper()
    wall = _paper("boundary.left.type=wall")
    assert energy_budget(piston) == pytest.approx(1800.0) and energy_budget(wall) == 0.0
    assert list(diagnostic_variables(piston, out([10.0, 5000.0]), ("realization",))["energy_budget_exceeded"][1]) == [0, 1]
    assert not diagnostic_variables(wall, out([10.0, 5000.0]), ("realization",))["energy_budget_exceeded"][1].any()


def test_state_divergence_is_the_first_stage_divergence():
    """T_ps uses scheme.state_divergence, the face-velocity divergence of the state itself from the face sweep
    of the first stage of the next step: in every cell with hot-spot heat it is the same bits as the
    divergence that first stage computes (scheme.stage_cells) from the sweep of a fresh buffer."""
    from pipeline.perf.bench import paper_params, paper_state
    from solver.scheme import (conserved_buffers, face_buffers, fill_ghosts, primitive_buffers, relax_all,
                               stage_cells, stage_faces, state_divergence)

    cells, nl = 48, 8
    prm = paper_params(cells)
    U0 = paper_state(prm, cells, nl, seed=4)
    out = integrate(U0, np.array([0.0, 2.0e-6]), prm, [S.F_T_PS], np.array([600.0]))
    assert (out["status"] == 0).all()
    nxg = cells + 2 * S.NG
    Un, Us, W = conserved_buffers(nxg, nl), conserved_buffers(nxg, nl), primitive_buffers(nxg, nl)
    for k in range(S.NVAR):
        Un[k][:] = out["U"][k]
    z = lambda *shape: np.zeros(shape)  # noqa: E731
    i64 = lambda: np.zeros(nl, dtype=np.int64)  # noqa: E731
    mask, status = np.ones(nl, dtype=np.bool_), np.zeros(nl, dtype=np.int32)
    smax = z(nl)
    relax_all(Un, W, smax, mask, status, i64(), z(nl), z(nl), i64(), i64(), i64(), prm)
    fill_ghosts(W, prm)
    F, Sl, WL, WR, HW = face_buffers(cells, nl)
    stage_faces(W, F, Sl, WL, WR, HW, cells + 1, prm)
    div = np.full((cells, nl), np.nan)
    state_divergence(F, div, prm)
    F2, Sl2, WL2, WR2, HW2 = face_buffers(cells, nl)
    stage_faces(W, F2, Sl2, WL2, WR2, HW2, cells + 1, prm)
    d_stage = z(cells, nl)
    stage_cells(Un, Us, W, 0.0, np.full(nl, 1e-9), mask, z(nl), status, i64(), z(nl), smax, i64(), z(cells, nl),
                d_stage, z(len(S.TRACKED), 2, nl), 0.5, F2, HW2, z(nl), z(nl), i64(), i64(), z(nl), z(cells, nl),
                np.zeros(cells, dtype=np.int8), z(cells, nl), cells, np.full(nl, cells, dtype=np.int64), mask.copy(),
                z(nl), prm)
    hot = (out["U"][S.EHS][S.NG:S.NG + cells] > 0).any(axis=1)
    assert hot.any() and not hot.all() and (status == 0).all()
    assert np.array_equal(div[hot], d_stage[hot]) and (d_stage[hot] < 0).any()
