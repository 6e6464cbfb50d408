"""Speed work: bit reproducibility across batch composition, the vectorisable elementary functions, and
the `hotspots bench` / `hotspots warmup` entry points (no timed assertions)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.perf.bench import paper_params, paper_state, paper_thresholds, run_bench
from pipeline.config import load_config
from solver import state as S
from solver.integrate import integrate

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ("frames", "time_above", "longest_above", "T_ps_max", "E_hs_max", "T_ps_int", "rate_int", "bed_time",
           "status", "fail_cell", "fail_time",
           "steps", "energy_reset_skips", "totals0", "totals1", "boundary_flux", "U")


def _batch(U, idx, prm, times, **kw):
    out = integrate(np.ascontiguousarray(U[:, :, idx]), times, prm, list(range(len(S.FIELD_NAMES))),
                    paper_thresholds(), **kw)
    return out


def _assert_same(ref, ref_cols, other, other_cols, label):
    for k in OUTPUTS:
        a = np.take(ref[k], ref_cols, axis=-1)
        b = np.take(other[k], other_cols, axis=-1)
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{label}: {k}"


@pytest.mark.parametrize("order, hotspot, flow", [(2, 1, S.FLOW_INSTANT), (1, 0, S.FLOW_INSTANT),
                                                 (2, 1, S.FLOW_FINITE_RATE)])
def test_realization_bits_do_not_depend_on_its_batch(order, hotspot, flow):
    """7 random beds (one of them failing) as one batch, alone, in batches of 3 and 4, reversed, inside a
    batch wider than one lane block, and on two threads: every output of every realization is bit-identical
    (np.array_equal).  The small batches are padded to a vector (state.VECTOR_LANES) with copies of their
    last bed, so this also checks that padding lanes change nothing and are dropped from every output."""
    cells = 48
    prm = paper_params(cells, order, hotspot)._replace(flow=flow, mu_acc=0.3)
    n_wide = S.LANES + 9  # one full lane block and a short one
    U = paper_state(prm, cells, n_wide, seed=11)
    # realization 5 starts with an inadmissible cell half-way through the run's domain of influence: it
    # fails at t = 0 (status, cell, time recorded) while its batch mates go on
    U[S.A_S, S.NG + 3, 5] = 1.2
    dt = prm.cfl * prm.dx / 3000.0
    times = np.array([0.0, 10 * dt, 25 * dt, 40 * dt])
    everyone = list(range(7))
    ref = _batch(U, everyone, prm, times)
    assert list(ref["status"]) == [0, 0, 0, 0, 0, S.FAIL_ALPHA, 0]
    assert np.isnan(ref["frames"][..., 5]).all() and np.isfinite(ref["frames"][..., 4]).all()
    assert np.all(ref["steps"][ref["status"] == 0] > 20)
    if hotspot:
        assert np.any(ref["time_above"] > 0) or np.any(ref["E_hs_max"] > 0)
    for r in everyone:
        _assert_same(ref, [r], _batch(U, [r], prm, times), [0], f"alone {r}")
    for part in ([0, 1, 2], [3, 4, 5, 6], [6, 2, 4], [5, 0, 3, 1]):
        _assert_same(ref, part, _batch(U, part, prm, times), list(range(len(part))), f"batch {part}")
    rev = everyone[::-1]
    _assert_same(ref, rev, _batch(U, rev, prm, times), everyone, "reversed")
    # the 7 at the start, in the middle and at the end of a wide batch (mixed with other beds)
    wide = list(range(7, n_wide))
    for pos in (0, S.LANES // 2, len(wide)):
        order_ = wide[:pos] + everyone + wide[pos:]
        _assert_same(ref, everyone, _batch(U, order_, prm, times), list(range(pos, pos + 7)), f"wide @{pos}")
    for block in (None, 2, 3):
        _assert_same(ref, everyone, _batch(U, everyone, prm, times, threads=2, block=block), everyone,
                     f"threads=2 block={block}")
    order_ = wide + everyone
    _assert_same(ref, everyone, _batch(U, order_, prm, times, threads=2), list(range(len(wide), n_wide)),
                 "wide, threads=2")


def test_elementary_functions_are_accurate():
    """vmath exp/log/pow/cbrt against the C library: within a few ulp, and exact special values."""
    from numba import njit

    from solver import vmath

    @njit
    def apply(x, y, out):
        for i in range(x.shape[0]):
            out[0, i] = vmath.exp(y[i])
            out[1, i] = vmath.log(x[i])
            out[2, i] = vmath.pow_pos(x[i], 5.5)
            out[3, i] = vmath.cbrt(x[i])

    rng = np.random.default_rng(0)
    x = np.concatenate([10 ** rng.uniform(-300, 300, 4000), rng.uniform(0.5, 2.0, 4000)])
    y = rng.uniform(-700, 700, x.size)
    out = np.empty((4, x.size))
    apply(x, y, out)

    def ulps(got, ref):
        return np.max(np.abs(got - ref) / np.spacing(np.abs(ref)))

    assert ulps(out[0], np.exp(y)) <= 2
    assert ulps(out[1], np.log(x)) <= 2
    near = slice(4000, None)  # pow where the isentrope uses it: ratio near 1
    assert ulps(out[2, near], x[near] ** 5.5) <= 8
    # cbrt: one Newton step (2y + x/y^2)/3 leaves the start's error squared (nothing) plus the rounding of the
    # step itself: y*y and the division (2u on the x/y^2 third), the sum (u), THIRD = fl(1/3) and the last
    # product (2u), with u half an ulp: below 4 ulp wherever the ISA rounds or contracts the step (2 ulp with
    # AVX-512 vectors, 4 with AVX2 ones).  Without the Newton step exp(log(x)/3) is 317 ulp off on these x.
    assert ulps(out[3], np.cbrt(x)) <= 4
    special = np.array([0.0, 1.0, math.inf, -1.0, math.nan])
    sp = np.empty((4, special.size))
    apply(np.where(special < 0, 1.0, special), special, sp)
    assert sp[0, 0] == 1.0 and sp[0, 2] == math.inf and sp[0, 3] == math.exp(-1.0) and math.isnan(sp[0, 4])
    assert sp[1, 0] == -math.inf and sp[1, 1] == 0.0 and sp[1, 2] == math.inf
    assert sp[3, 0] == 0.0 and sp[3, 1] == 1.0 and sp[3, 2] == math.inf


def test_bench_prints_one_json_object(capsys):
    """`hotspots bench` prints exactly one line of JSON whose numbers mean what bench.py says: the step counts
    are those of the same problems integrated here (paper problem, first order at CFL 0.8, second order at
    0.5, ``steps`` fixed steps' worth of time), the grind times obey ns_per_cell_step = NVAR * order *
    ns_per_cell_eq_rhs, and the whole run is configs/paper.yaml (34 us, 171 frames every 0.2 us) with
    ns_per_cell_step = 1e9 wall_s / (cells * steps * realizations).  A normalisation that forgets the
    realizations or the order, a step count of another problem, or extra output on stdout fails."""
    from pipeline.perf.bench import C_EST, FIELDS
    from pipeline.run.parameters import output_times

    res = run_bench(cells=16, realizations=4, steps=5, threads=[1], repeats=1, chunk_realizations=3)
    out = capsys.readouterr().out
    assert out.endswith("\n") and out.count("\n") == 1
    printed = json.loads(out)
    assert printed["cells"] == 16 and printed["realizations"] == 4
    steps = printed["steps"] if isinstance(printed["steps"], dict) else dict.fromkeys(
        ("first_order", "second_order", "full"), printed["steps"])
    for name, (order, hotspot) in (("first_order", (1, 0)), ("second_order", (2, 0)), ("full", (2, 1))):
        prm = paper_params(16, order, hotspot)
        t_end = 5 * prm.cfl * prm.dx / C_EST
        direct = integrate(paper_state(prm, 16, 4), np.array([0.0, t_end]), prm, FIELDS, paper_thresholds())
        assert steps[name] == pytest.approx(direct["steps"].mean(), rel=1e-12), name
        assert steps[name] >= 5  # the bed's c_f (~3000 m/s) is at least C_EST
        per_step, per_rhs = printed["ns_per_cell_step"][name], printed["ns_per_cell_eq_rhs"][name]
        assert set(per_step) == set(per_rhs) == {"1"} and per_step["1"] > 0
        assert per_step["1"] == pytest.approx(S.NVAR * order * per_rhs["1"], rel=1e-12)
    whole = printed["whole_run"]
    paper_times = output_times(load_config(ROOT / "configs" / "paper.yaml"))
    assert whole["frames"] == paper_times.size == 171 and whole["t_end"] == pytest.approx(paper_times[-1])
    assert whole["ns_per_cell_step"]["1"] == pytest.approx(
        1e9 * whole["wall_s"]["1"] / (16 * whole["steps"] * 4), rel=1e-9)
    assert whole["steps"] > 100 * steps["full"] / 5 * 0.5  # the whole 34 us, not the fixed-step window
    for key in ("compile_s", "cpu", "cores", "numba", "lanes", "threading_layer"):
        assert key in printed
    assert printed["lanes"] == S.LANES and res["cells"] == 16
    # the F2 variant (model.flow: finite_rate) is timed beside the F0 ones
    assert printed["ns_per_cell_step"]["full_finite_rate"]["1"] > 0 and printed["steps_finite_rate"] > 0
    assert printed["whole_run_finite_rate"]["ns_per_cell_step"]["1"] > 0
    # the pore-shell model (docs/hotspot_shell.md 8) does not feed back into the flow: the same steps as the closure
    assert printed["whole_run_shell"]["steps"] == whole["steps"]
    assert printed["whole_run_shell"]["ns_per_cell_step"]["1"] > 0
    # the chunk job: a run-chunk --timing of the same paper problem, 3 realizations on 16 cells
    job = printed["chunk_job"]
    assert (job["cells"], job["realizations"]) == (16, 3) and job["steps"] == pytest.approx(whole["steps"], rel=0.05)
    # what --save stores: the chunk job's own figures, F2's grind time by the whole runs' F2/F0 ratio
    from pipeline.perf.bench import machine_figures

    fig = machine_figures(printed)
    assert fig["grind_ns"]["kapila"] == job["solve_ns_per_cell_step"]
    assert fig["grind_ns"]["finite_rate"] / fig["grind_ns"]["kapila"] == pytest.approx(
        printed["whole_run_finite_rate"]["ns_per_cell_step"]["1"] / whole["ns_per_cell_step"]["1"])
    assert (fig["job_fixed_cpu_s"], fig["output_ns_per_value"]) == (job["fixed_cpu_s"], job["output_ns_per_value"])


#: the kernels compile_kernels builds outside the time loop (the parallel warm-up's two halves), by module
STANDALONE = {"SC": ("stage_faces", "stage_cells", "relax_all", "fill_ghosts", "conserved_buffers",
                     "primitive_buffers", "face_buffers", "state_divergence"),
              "I": ("hotspot_step", "_totals", "hotspot_buffers", "record_lanes", "transport", "rest_front")}
# print every solver dispatcher's compiled or loaded signatures and cache statistics, as JSON, on stdout
_DUMP = ("import json, numba\n"
         "from solver import integrate as I, scheme as SC\n"
         "ks = {f'{m.__name__}.{n}': k for m in (I, SC) for n, k in vars(m).items()\n"
         "      if isinstance(k, numba.core.dispatcher.Dispatcher)}\n"
         "print(json.dumps({n: [[str(t) for t in s] for s in k.signatures] + [sum(k.stats.cache_hits.values()), "
         "sum(k.stats.cache_misses.values())] for n, k in ks.items() if k.signatures}))\n")


def _python(code, **env):
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_NUM_THREADS="1", **env),
                       capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def test_warm_up_loads_every_kernel_a_run_uses_with_its_types():
    """`hotspots warmup --jobs 2` (bench.warm_up) prepares every kernel a run of the config calls, with the
    run's types: in a process that warms up (its second process compiling the stage kernels), then in a new
    process that runs the config (a short deterministic run, the serial entry point of the chunk jobs), every
    solver kernel the run calls has only signatures the warm-up has too, and the run loads each from the
    cache (hits, no misses: a kernel Numba cannot cache would compile in every job).  A warm-up that
    compiles with other argument types (a list where the run passes an array, int thresholds, another
    Params type) or misses a kernel fails, naming it.  (Numba's cache is keyed by signature: the same
    signatures are the same cache entries, so this needs no cold compile.)"""
    cfg_path = ROOT / "configs" / "verification" / "hmx_air_compaction.yaml"
    warm = json.loads(_python("from pipeline.config import load_config\nfrom pipeline.perf.bench import warm_up\n"
                              f"warm_up(load_config({str(cfg_path)!r}), jobs=2)\n" + _DUMP).splitlines()[-1])
    run = json.loads(_python(
        "import pipeline\nfrom pipeline.config import load_config\nfrom pipeline.run.simulate import deterministic_dataset\n"
        f"deterministic_dataset(load_config({str(cfg_path)!r}, ['time.t_end=1.0e-6', 'time.output_interval=0.5e-6', "
        "'analysis.probe.t=1.0e-6']))\n" + _DUMP).splitlines()[-1])
    assert "solver.integrate.integrate_block" in run
    for name, (*sigs, hits, misses) in run.items():
        assert name in warm and set(map(tuple, sigs)) <= set(map(tuple, warm[name][:-2])), \
            f"{name}: the run's types are not the warm-up's"
        assert hits and not misses, f"{name}: not loaded from the cache ({misses} misses)"


def test_standalone_kernels_have_the_types_of_the_time_loop():
    """The parallel warm-up compiles the stage kernels (scheme.stage_faces, stage_cells) and the other kernels
    outside the time loop (solver.integrate.compile_kernels) so that integrate_block finds them in the Numba
    cache.  That only helps if the argument types are exactly those inside integrate_block: with the
    standalone kernels built first (one signature each), compiling the time loop (here without its cache, so
    that it is typed again; its callees come from the cache) must add no second signature to any of them.
    One compile of the time loop's own body, not of the whole solver."""
    kernels = ", ".join(f"{m}.{k}" for m, names in STANDALONE.items() for k in names)
    out = _python(
        "import numba, numpy as np, pipeline\n"
        "from pipeline.perf.bench import FIELDS, paper_params, paper_state, paper_thresholds\n"
        "from solver import flags, integrate as I, scheme as SC\n"
        "prm = paper_params(16, 2, 1)\n"
        "I.compile_kernels(prm, 'stage'); I.compile_kernels(prm, 'others')\n"
        f"kernels = ({kernels},)\n"
        "before = [len(k.signatures) for k in kernels]\n"
        "I.integrate_block = numba.njit(**dict(flags.ALLOCATING, cache=False))(I.integrate_block.py_func)\n"
        "I.integrate(paper_state(prm, 16, 3), np.array([0.0, 1e-8]), prm, FIELDS, paper_thresholds())\n"
        "assert not sum(I.integrate_block.stats.cache_hits.values()) and I.integrate_block.signatures\n"
        "print([k.__name__ for k, b in zip(kernels, before) if b != 1 or len(k.signatures) != 1])\n")
    assert out.strip() == "[]", f"kernels compiled twice (types differ): {out}"
