"""The solver's exact residence-time accumulators against a triangular pulse with a closed-form answer."""
import numpy as np
import pytest

from solver.integrate import accumulate_residence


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
