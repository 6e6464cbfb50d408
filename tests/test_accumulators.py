"""The solver's exact residence-time accumulators against a triangular pulse with a closed-form answer and
against the reference reductions of tests/reference/timeseries.py on random series."""
import numpy as np
import pytest

from reference.timeseries import longest_time_above, residence_time
from solver.hotspot_pass import accumulate_residence


def _pulse(t, t0, width, peak, base=300.0):
    """Triangular pulse: base + (peak - base)(1 - |t - t0|/width) inside |t - t0| < width."""
    return base + (peak - base) * np.clip(1.0 - np.abs(t - t0) / width, 0.0, None)


@pytest.mark.parametrize("dt", [1e-9, 2.5e-10])
def test_triangular_pulses(dt):
    """Two pulses in one cell: total time above = sum of the exact widths, longest = the wider one.

    Above T_ig a pulse of half-width w and peak P stays for 2 w (P - T_ig)/(P - base); the step rule
    (the end-of-step value decides the whole step) is exact to within one step per crossing pair.
    """
    T_ig = np.array([600.0, 650.0, 800.0])
    nsteps = int(round(2e-6 / dt))
    t_end = np.arange(1, nsteps + 1) * dt
    T = _pulse(t_end, 0.5e-6, 0.2e-6, 700.0) + _pulse(t_end, 1.4e-6, 0.3e-6, 900.0) - 300.0
    lanes = 3
    shape = (T_ig.size, 1, lanes)
    time_above, run_above, longest_above = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    mask = np.array([True, True, False])  # the third lane (a finished or failed realization) must not change
    dts = np.full(lanes, dt)
    for n in range(nsteps):
        accumulate_residence(0, np.full(lanes, T[n]), dts, mask, T_ig, time_above, run_above, longest_above)
    exact_1 = 2 * 0.2e-6 * (700.0 - T_ig) / 400.0
    exact_2 = 2 * 0.3e-6 * (900.0 - T_ig) / 600.0
    exact_1 = np.clip(exact_1, 0, None)
    for lane in (0, 1):
        np.testing.assert_allclose(time_above[:, 0, lane], exact_1 + exact_2, atol=2 * dt, rtol=0)
        np.testing.assert_allclose(longest_above[:, 0, lane], np.maximum(exact_1, exact_2), atol=2 * dt, rtol=0)
    assert not time_above[:, 0, 2].any() and not longest_above[:, 0, 2].any()
    assert time_above[2, 0, 0] == pytest.approx(exact_2[2], abs=2 * dt) and exact_1[2] == 0.0


def test_random_series_match_the_reference_reductions():
    """Random temperatures around the thresholds with a random step per lane and step, and lanes that stop
    stepping at random (mask False: the step does not exist for that lane, it neither adds time nor ends a
    run).  time_above is the reference total time above of the lane's own steps, longest_above its
    longest run; a run that an idle step interrupted, or a step counted with another lane's dt, breaks it."""
    rng = np.random.default_rng(17)
    T_ig = np.array([600.0, 650.0, 700.0])
    lanes, nsteps = 8, 400
    T = 650.0 + 80.0 * np.cumsum(rng.standard_normal((nsteps, lanes)), axis=0) / 6.0
    dt = rng.uniform(1e-10, 3e-10, (nsteps, lanes))
    mask = rng.random((nsteps, lanes)) < 0.85
    shape = (T_ig.size, 1, lanes)
    time_above, run_above, longest_above = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    for n in range(nsteps):
        accumulate_residence(0, T[n], dt[n], mask[n], T_ig, time_above, run_above, longest_above)
    for r in range(lanes):
        own = mask[:, r]
        for k, thr in enumerate(T_ig):
            assert time_above[k, 0, r] == pytest.approx(residence_time(T[own, r], dt[own, r], thr), rel=1e-12)
            assert longest_above[k, 0, r] == pytest.approx(longest_time_above(T[own, r], dt[own, r], thr),
                                                           rel=1e-12)
    assert (longest_above < time_above).any() and (longest_above > 0).sum() >= lanes  # several runs exercised


def test_residence_skip_changes_nothing():
    """hotspot_step skips the residence pass of cells that cannot change (no lane above the lowest
    threshold, no run going); the accumulators must be the same bits as with the pass run in every cell,
    through passages above, cooling below, and lanes that stop stepping (mask False) at random."""
    from pathlib import Path

    from pipeline.config import load_config
    from pipeline.run.parameters import solver_params
    from solver import state as S
    from solver.eos import hugoniot_temperature
    from solver.hotspot_pass import hotspot_buffers, hotspot_step
    from passes import shell_arguments
    from solver.scheme import primitive_buffers

    prm = solver_params(load_config(Path(__file__).resolve().parents[1] / "configs" / "paper.yaml"))
    rng = np.random.default_rng(3)
    nx, nl, nsteps = 5, 8, 80
    pressures = 10 ** np.linspace(5, 9.5, 50)
    T_of_p = np.array([hugoniot_temperature(p, prm.p_ref, prm.rho_s_ref, prm.g1, prm.pi1, prm.cv1)
                       for p in pressures])
    T_ig = np.quantile(T_of_p, [0.6, 0.7, 0.9])  # thresholds inside the range of T_c
    W = primitive_buffers(nx + 2 * S.NG, nl)
    inner = slice(S.NG, S.NG + nx)
    W[S.W_A][inner], W[S.W_RS][inner], W[S.W_RG][inner] = 0.8, 1903.0, 1.16
    W[S.W_NG][inner] = 1.0e11  # E_hs = 0: T_ps = T_c(p), no pore heating
    runs = []
    for skip in (True, False):
        acc = [np.zeros((T_ig.size, nx, nl)) for _ in range(3)]
        T_ps, T_max, residence = np.zeros((nx, nl)), np.zeros((nx, nl)), np.zeros(nx, dtype=np.int8)
        step_rng = np.random.default_rng(11)
        n_skipped = 0
        for n in range(nsteps):
            # each cell is hot in some lanes during passages, cold in all lanes in between
            hot = (np.sin(0.3 * n + np.arange(nx))[:, None] > 0.2) & (step_rng.random((nx, nl)) < 0.6)
            W[S.W_P][inner] = np.where(hot, step_rng.choice(pressures[-10:], (nx, nl)), 1e5)
            mask = step_rng.random(nl) < 0.8
            dt = step_rng.uniform(1e-10, 2e-10, nl)
            if not skip:
                residence[:] = 1
            n_skipped += int(np.sum((residence == 0) & ~hot.any(axis=1)))
            hotspot_step(W, np.zeros((nx, nl)), dt, np.zeros(nl), mask, T_ps, T_ig, acc[0], acc[1], acc[2],
                         residence, T_max, np.zeros(nl), np.zeros((nx, nl)), np.zeros((nx, nl)), np.zeros((nx, nl)),
                         hotspot_buffers(nl), np.full(nl, 3000.0), np.zeros((nx, nl)),
                         np.zeros(nx, dtype=np.int8), np.zeros((nx, nl)), *shell_arguments(prm, nx, nl, T_ig.size),
                         prm)
        runs.append((acc, T_ps, T_max, n_skipped))
    (acc_a, T_a, M_a, skipped), (acc_b, T_b, M_b, _) = runs
    assert skipped > 20  # the skip was exercised
    assert acc_a[0].any() and acc_a[2].any()  # and so were passages above
    for a, b in zip(acc_a + [T_a, M_a], acc_b + [T_b, M_b]):
        assert np.array_equal(a, b)
