"""The ``hotspots`` command line (design.md section 4).

Exit codes (pipeline/errors.py): 0 success, 2 bad input (config, arguments, unreadable or unwritable file),
3 a numerical failure the run could not recover from, 1 anything else.

Every verb is a subparser whose ``func`` default is its handler; a verb that takes a CONFIG gets the loaded
Config (``handler(args, cfg)``), ``bench`` and ``convergence`` get the arguments only.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .run import timing
from .errors import EXIT_INPUT, EXIT_NUMERICAL, BadInput, IncompleteOutput, NumericalFailure


def _thread_list(text):
    try:
        values = [int(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers >= 1, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers >= 1, got {text!r}")
    return values


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return v


def _verb(sub, name, func, help, config=True, load=True):
    """A subparser for ``name`` run by ``func``; ``config``: it takes CONFIG and ``-s``; ``load``: main loads
    the Config and calls ``func(args, cfg)`` (otherwise ``func(args)``)."""
    p = sub.add_parser(name, help=help)
    if config:
        p.add_argument("config", help="study YAML file")
        p.add_argument("-s", "--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a config key (repeatable), e.g. -s grid.cells=400")
    p.set_defaults(func=func, load=config and load)
    return p


def _output(p, **kw):
    p.add_argument("-o", "--output", required=True, **kw)


def _threads(p):
    p.add_argument("--threads", type=int, default=1)


def _sigma_index(p):
    p.add_argument("--sigma-index", type=int, required=True)


def _files_to_one(sub, name, func, help, inputs):
    """A verb that reads the files ``inputs`` (one or more) and writes one output."""
    p = _verb(sub, name, func, help)
    _output(p)
    p.add_argument(inputs, nargs="+")


def _parser():
    ap = argparse.ArgumentParser(prog="hotspots", description="Hot-spot statistics of granular compaction waves "
                                 "(Kapila five-equation model, pore-surface temperature, Monte Carlo).")
    sub = ap.add_subparsers(dest="verb", required=True)

    _verb(sub, "check-config", _check_config, "validate a config, print the resolved YAML and (on stderr) the cost")

    p = _verb(sub, "simulate", _simulate, "one run written as (x, t) NetCDF")
    _output(p)
    p.add_argument("--realization", type=int, help="run this Monte Carlo realization instead of the mean bed")
    p.add_argument("--sigma-index", type=int, default=0)
    p.add_argument("--normals", help="run the field of these standard normals (a .npy file or text, one per cell; "
                   "pipeline.run.fields.porosity_from_normals) instead of the mean bed")
    _threads(p)

    p = _verb(sub, "run-chunk", _run_chunk, "one chunk of realizations written as (realization, x, t) NetCDF")
    _sigma_index(p)
    p.add_argument("--chunk", type=int, required=True)
    _output(p)
    _threads(p)
    p.add_argument("--timing", action="store_true", help="report where the job's wall and CPU time go: a table "
                   "on stderr and one JSON object on stdout (pipeline/run/timing.py)")

    p = _verb(sub, "reduce", _reduce, "per-sigma products from the chunk files of one sigma")
    _sigma_index(p)
    _output(p)
    p.add_argument("chunks", nargs="+")

    _files_to_one(sub, "summarize", _summarize, "across-sigma summary from the per-sigma products", "products")

    p = _verb(sub, "figures", _figures, "the paper's figures as PNG")
    p.add_argument("--out-dir", required=True)
    p.add_argument("--summary", required=True, help="summary NetCDF from `hotspots summarize`")
    p.add_argument("products", nargs="+", help="per-sigma product files (for a sweep: the points' summaries)")

    p = _verb(sub, "warmup", _warmup, "compile the Numba kernels once (the workflow runs it before the fan-out)")
    p.add_argument("-o", "--output", help="touch this file when done")
    p.add_argument("--threads", type=int, default=1, help="also compile the threaded entry point when > 1")
    p.add_argument("--jobs", type=_positive_int, default=2,
                   help="processes that share the cold compile (default 2; 1: this process only)")

    p = _verb(sub, "rare-level", _rare_level, "one level of the subset simulation of one sigma (physics.md 6.5)")
    _sigma_index(p)
    p.add_argument("--level", type=int, required=True)
    p.add_argument("--previous", help="level file of level - 1 (required for level >= 1)")
    _output(p)
    _threads(p)

    _files_to_one(sub, "rare-product", _rare_product, "rare_events.nc from the last level file of every sigma",
                  "levels")

    p = _verb(sub, "rare-mc", _rare_mc, "plain Monte Carlo of the rare-event performance functions (reference)")
    _sigma_index(p)
    p.add_argument("--start", type=int, default=0, help="first realization")
    p.add_argument("--count", type=_positive_int, required=True, help="number of realizations")
    _output(p)
    _threads(p)

    p = _verb(sub, "rare-figure", _rare_figure, "P[E] against T_ig per sigma (log axis) beside plain Monte Carlo")
    p.add_argument("--product", required=True, help="rare_events.nc")
    _output(p)
    p.add_argument("--mc", nargs="*", default=[], help="rare-mc files or Monte Carlo chunk files")

    p = _verb(sub, "sensitivity-chunk", _sensitivity_chunk, "one chunk job of the sensitivity study's runs")
    p.add_argument("--chunk", type=int, required=True)
    _output(p)
    _threads(p)

    p = _verb(sub, "sensitivity-product", _sensitivity_product, "sensitivity.nc (indices with intervals) from the "
              "chunk files of the sensitivity study")
    _output(p, help="sensitivity.nc")
    p.add_argument("--figure", help="also write the bar chart (PNG) here")
    p.add_argument("chunks", nargs="+")

    p = _verb(sub, "serve", _serve, "serve one realization as an UM-Bridge model on the loopback interface")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--parameter", dest="parameters", action="append", metavar="KEY.PATH",
                   help="a config key path of the model's first input vector (repeatable; default: the inputs of "
                        "the config's sensitivity block)")
    p.add_argument("--sigma-index", type=int, default=0, help="the porosity.sigma of the field")
    _threads(p)
    p = _verb(sub, "mlmc-level", _mlmc_level, "multilevel Monte Carlo: samples start..start+count-1 of one level "
              "(coupled pairs, one bed on both grids) of one sigma")
    _sigma_index(p)
    p.add_argument("--level", type=int, help="level (required unless --plain)")
    p.add_argument("--start", type=int, default=0, help="first sample")
    p.add_argument("--count", type=_positive_int, required=True, help="number of samples")
    p.add_argument("--plain", action="store_true", help="plain Monte Carlo realizations on the finest grid instead")
    _output(p)
    _threads(p)

    p = _verb(sub, "mlmc-plan", _mlmc_plan, "multilevel Monte Carlo: one round of the adaptive allocation (the "
              "samples per level the next round needs) from the level files of the previous round")
    _sigma_index(p)
    p.add_argument("--round", type=int, required=True)
    p.add_argument("--previous", help="plan of round - 1 (required for round >= 1)")
    _output(p)
    p.add_argument("--levels", nargs="+", default=[], help="level files the previous plan asked for (round >= 1)")

    p = _verb(sub, "mlmc", _mlmc, "multilevel Monte Carlo: mlmc.nc (estimates, per-level diagnostics, rates) and "
              "its figure from the level files of every sigma")
    _output(p, help="mlmc.nc")
    p.add_argument("--figure", help="also write the figure (PNG) here")
    p.add_argument("--plain", action="append", default=[], metavar="FILE",
                   help="a plain Monte Carlo file (mlmc-level --plain), the reference (repeatable)")
    p.add_argument("levels", nargs="+", help="level files")

    p = _verb(sub, "convergence", _convergence, "mesh-convergence study (F0 and F2): the convergence.nc product "
              "and its figure", load=False)
    _output(p, help="convergence.nc")
    p.add_argument("--figure", help="also write the figure (PNG) here (the pathwise figure when the study has no "
                   "deterministic part)")
    p.add_argument("--pathwise-figure", help="also write the pathwise figure of the Monte Carlo part (PNG) here")
    p.add_argument("--shell-figure", help="also write the figure of the pore-shell part (PNG) here")
    p.add_argument("--jobs", type=_positive_int, default=1, help="processes for the runs of the study")

    p = _verb(sub, "stage-file", _stage_file, "write a workflow stage file <dir>/stages/<stage>-<digest>.yaml (run by "
              "the Snakefile's stage_file rule, which hands over the workflow's config)", config=False)
    _output(p)

    p = _verb(sub, "bench", _bench, "grind-time benchmark; prints one JSON object", config=False)
    p.add_argument("--cells", type=_positive_int, default=200)
    p.add_argument("--realizations", type=_positive_int, default=64)
    p.add_argument("--steps", type=_positive_int, default=200, help="time steps per measurement")
    p.add_argument("--threads", type=_thread_list, default=[1, 2], help="comma-separated thread counts")
    p.add_argument("--no-whole-run", dest="whole_run", action="store_false",
                   help="skip the full model over the whole paper problem (about 10 s)")
    p.add_argument("--chunk-realizations", type=_positive_int, default=None,
                   help="realizations of the timed chunk job (default: the paper study's chunk size)")
    p.add_argument("--no-chunk-job", dest="chunk_job", action="store_false",
                   help="skip the timed `run-chunk --timing` of the paper study (about 30 s)")
    p.add_argument("--save", action="store_true", help="store this machine's figures for the cost model "
                   "(pipeline/perf/machine.py; read by check-config and the workflow)")
    return ap


def _check_output(path):
    """Fail early (exit 2) when the output location cannot be written."""
    d = Path(path).resolve().parent
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BadInput(f"{path}: cannot create the output folder: {e.strerror}") from None
    if not os.access(d, os.W_OK):
        raise BadInput(f"{path}: output folder is not writable")


def _check_inputs(paths):
    for f in paths:
        if not os.path.isfile(f) or not os.access(f, os.R_OK):
            raise BadInput(f"{f}: cannot read input file")


def _write(ds, path, dtype):
    """write_netcdf (``ds`` an xarray Dataset) or write_variables (``ds`` a (data, coords, attrs) tuple) with
    OS errors (permissions, full disk) reported as bad input; nothing is left behind."""
    from .run.netcdf import write_netcdf, write_variables

    try:
        if isinstance(ds, tuple):
            write_variables(path, *ds, dtype)
        else:
            write_netcdf(ds, path, dtype)
    except OSError as e:
        raise BadInput(f"{path}: cannot write: {e.strerror or e}") from None


def _progress(msg):
    print(f"[hotspots] {msg}", file=sys.stderr, flush=True)


def main(argv=None):
    ap = _parser()
    args = ap.parse_args(argv)
    if getattr(args, "timing", False):
        timing.start()
    with timing.phase("config (import, load, validate)"):
        from .config import ConfigError, load_config
    try:
        if args.load:
            with timing.phase("config (import, load, validate)"):
                cfg = load_config(args.config, args.overrides)
            return args.func(args, cfg)
        return args.func(args)
    except ConfigError as e:
        for line in e.errors:
            print(f"config error: {line}", file=sys.stderr)
        return EXIT_INPUT
    except BadInput as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except NumericalFailure as e:
        print(f"numerical failure: {e}", file=sys.stderr)
        return EXIT_NUMERICAL
    except IncompleteOutput as e:  # the outputs that could be made are written
        for msg, trace in e.failures:
            print(f"error: {msg}", file=sys.stderr)
            print(trace, end="", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # anything else: one line and exit 1; HOTSPOTS_DEBUG=1 shows the traceback
        if os.environ.get("HOTSPOTS_DEBUG"):
            raise
        print(f"internal error: {type(e).__name__}: {e} (set HOTSPOTS_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1


# ----------------------------------------------------------------------------------------------------
# The checks several verbs share, in the order they run
# ----------------------------------------------------------------------------------------------------


def _one_point(args, cfg):
    """A sweep config is refused by the verbs that run or reduce one point of it."""
    if cfg.sweep is not None:
        raise BadInput(f"sweep: `hotspots {args.verb}` runs one point of a sweep; give it that point's config "
                       f"(results/<study>/point_<n>/config.yaml, written by the workflow)")


def _not_too_big(cfg):
    """The memory refusal (pipeline/perf/cost.py), before anything is allocated."""
    from .perf.cost import estimate_study

    refusal = estimate_study(cfg).too_big()
    if refusal:
        raise BadInput(refusal)


def _solver_options(cfg):
    """Unsupported options are reported before any work starts."""
    from .run.parameters import solver_params

    solver_params(cfg)


def _before_a_run(args, cfg):
    """simulate and run-chunk: one point, not too big, supported options, a writable output, in that order."""
    _one_point(args, cfg)
    _not_too_big(cfg)
    _solver_options(cfg)
    _check_output(args.output)


def _sigma_in_range(cfg, sigma_index):
    if not 0 <= sigma_index < len(cfg.porosity.sigma):
        raise BadInput(f"--sigma-index: expected 0..{len(cfg.porosity.sigma) - 1}, got {sigma_index}")


def _monte_carlo_products(cfg):
    if cfg.porosity is None:
        raise BadInput("porosity: products need a Monte Carlo study (porosity is null)")


def _rare_verb(args, cfg):
    """The checks of the subset-simulation verbs (physics.md 6.5; pipeline/rare/study.py)."""
    if cfg.porosity is None or cfg.rare_event is None:
        raise BadInput("porosity, rare_event: the rare-event verbs need both blocks (got null)")
    if getattr(args, "sigma_index", None) is not None:
        _sigma_in_range(cfg, args.sigma_index)
    _check_output(args.output)


# ----------------------------------------------------------------------------------------------------
# The verbs
# ----------------------------------------------------------------------------------------------------


def _bench(args):
    from .perf.bench import run_bench

    try:
        run_bench(args.cells, args.realizations, args.steps, args.threads, whole_run=args.whole_run,
                  chunk_realizations=args.chunk_realizations if args.chunk_job else 0, save=args.save)
    except ValueError as e:
        raise BadInput(str(e)) from None
    return 0


def _stage_file(args):
    from .workflow import WORKFLOW_ENV, write_stage_file

    try:  # checked before anything is written (no folder is made for a refused name)
        written = write_stage_file(args.output, os.environ.get(WORKFLOW_ENV))
    except OSError as e:
        raise BadInput(f"{args.output}: cannot write: {e.strerror or e}") from None
    for path in written:
        _progress(f"wrote {path}")
    return 0


def _convergence(args):
    from .studies.convergence import load_study, run_study
    from .run.netcdf import write_netcdf

    _check_inputs([args.config])
    cfg, study = load_study(args.config, args.overrides)
    _solver_options(cfg)
    _check_output(args.output)
    for fig in (args.figure, args.pathwise_figure, args.shell_figure):
        if fig:
            _check_output(fig)
    _progress(f"convergence {args.config}: grids {study['cells'] if study['deterministic'] else '(none)'}, "
              f"rate factors {study['rate_factors']}, Monte Carlo grids {study['mc_cells']}, flows {study['mc_flows']}"
              + (f"; pore shell: grids {study['shell_cells'] or study['cells']}, nodes {study['shell_nodes']}, piston "
                 f"velocities {study['shell_velocities'] or [cfg.boundary.left.velocity]} m/s" if study.get("shell_nodes")
                 else ""))
    ds = run_study(cfg, study, jobs=args.jobs, log=lambda key, m: _progress(f"  {key}: {m}"))
    write_netcdf(ds, args.output)
    from .studies.convergence import convergence_figure, pathwise_figure, shell_figure

    if args.figure:
        (convergence_figure if study["deterministic"] else pathwise_figure)(ds, args.figure)
    if args.pathwise_figure:
        pathwise_figure(ds, args.pathwise_figure)
    if args.shell_figure:
        shell_figure(ds, args.shell_figure)
    _progress(f"wrote {args.output}")
    return 0


def _check_config(args, cfg):
    from .perf.cost import estimate_study

    est = estimate_study(cfg)
    refusal = est.too_big()
    if refusal:
        raise BadInput(refusal)
    sys.stdout.write(cfg.to_yaml())
    for line in est.lines():
        _progress(line)
    if cfg.sensitivity is not None:
        from .sensitivity.analysis import estimate_cost, n_chunks

        runs, batches, cpu = estimate_cost(cfg)
        _progress(f"sensitivity: {runs} runs in {n_chunks(cfg)} chunk jobs, {batches} solver batches, about "
                  f"{cpu:.3g} CPU-s at the grind time above")
    return 0


def _warmup(args, cfg):
    from .perf.bench import warm_up

    _one_point(args, cfg)
    _solver_options(cfg)
    warm_up(cfg, threads=args.threads, jobs=args.jobs)
    if args.output:
        _check_output(args.output)
        Path(args.output).write_text("numba kernels compiled\n")
    return 0


def _simulate(args, cfg):
    from .run.simulate import deterministic_dataset, sample_fields

    _before_a_run(args, cfg)
    alpha = None
    extra = {}
    if args.normals is not None and args.realization is not None:
        raise BadInput("--normals, --realization: expected one of them, got both")
    if args.normals is not None:
        alpha, extra = _field_of_normals(cfg, args.normals, args.sigma_index)
    if args.realization is not None:
        if cfg.porosity is None:
            raise BadInput("--realization needs a porosity block in the config")
        _sigma_in_range(cfg, args.sigma_index)
        if args.realization < 0:
            raise BadInput(f"--realization: expected >= 0, got {args.realization}")
        f, rej = sample_fields(cfg, args.sigma_index, [args.realization])
        alpha = f[:, 0]
        extra = {"realization": args.realization, "sigma": cfg.porosity.sigma[args.sigma_index],
                 "rejections": int(rej[0])}
    _progress(f"simulate {args.config}: {cfg.grid.cells} cells to t = {cfg.time.t_end:g} s")
    ds = deterministic_dataset(cfg, alpha, extra_attrs=extra, threads=args.threads)
    _write(ds, args.output, cfg.frame_dtype)
    _progress(f"wrote {args.output} ({int(ds['steps'])} steps, {ds.attrs['wall_time_s']:.2f} s)")
    return 0


def _field_of_normals(cfg, path, sigma_index):
    """alpha_s of the standard normals in ``path`` (.npy, or text), mapped by porosity_from_normals."""
    import numpy as np

    from .run.fields import field_normals, porosity_from_normals

    if cfg.porosity is None:
        raise BadInput("--normals needs a porosity block in the config")
    _sigma_in_range(cfg, sigma_index)
    _check_inputs([path])
    try:
        z = np.load(path) if str(path).endswith(".npy") else np.loadtxt(path)
    except (OSError, ValueError) as e:
        raise BadInput(f"{path}: cannot read the standard normals: {e}") from None
    z = np.asarray(z, dtype=np.float64).ravel()
    por = cfg.porosity
    n = field_normals(por, cfg.grid.cells, cfg.grid.length)
    if z.size != n or not np.isfinite(z).all():
        raise BadInput(f"{path}: expected {n} finite standard normals (one per cell, or per grain of a physical "
                       f"bed), got {z.size} values")
    alpha, inside = porosity_from_normals(z[None, :], por.mean, por.sigma[sigma_index], por.field.type,
                                          por.field.correlation_length, cfg.dx, tuple(por.bounds),
                                          grain_size=por.field.grain_size, length=cfg.grid.length,
                                          cells=cfg.grid.cells)
    if not inside[0]:
        raise BadInput(f"{path}: the standard normals give a field outside porosity.bounds")
    return alpha[0], {"normals": str(path), "sigma": por.sigma[sigma_index]}


def _run_chunk(args, cfg):
    if args.timing:
        with timing.phase("imports"):
            import netCDF4  # noqa: F401  (imported by the write)

            from .perf import bench
            from .run import simulate  # noqa: F401
    from .run.simulate import check_chunk_arguments, chunk_variables

    with timing.phase("checks"):
        _before_a_run(args, cfg)
        try:
            check_chunk_arguments(cfg, args.sigma_index, args.chunk)
        except ValueError as e:
            raise BadInput(str(e)) from None
    if args.timing:
        from .perf.bench import load_kernels

        load_kernels(cfg, args.threads)
    _progress(f"chunk sigma[{args.sigma_index}], chunk {args.chunk}: advancing "
              f"{len(cfg.chunk_realizations(args.chunk))} realizations, {cfg.grid.cells} cells to "
              f"t = {cfg.time.t_end:g} s")
    try:
        data, coords, attrs = chunk_variables(cfg, args.sigma_index, args.chunk, threads=args.threads)
    except ValueError as e:
        raise BadInput(str(e)) from None
    with timing.phase("NetCDF write (encode, compress, HDF5, rename)"):
        _write((data, coords, attrs), args.output, cfg.output.dtype)  # a chunk keeps the audit's totals, not its fields
    status = data["status"][1]
    _progress(f"chunk sigma[{args.sigma_index}] = {coords['sigma'][1]:g}, chunk {args.chunk}: "
              f"{status.size} realizations, {int((status != 0).sum())} failed, {attrs['wall_time_s']:.1f} s "
              f"-> {args.output}")
    if args.timing:
        from .perf.bench import report_chunk_job

        report_chunk_job(cfg, args, (data, coords, attrs), _progress)
    return 0


def _reduce(args, cfg):
    from .products.reduce import reduce_sigma

    _one_point(args, cfg)
    _monte_carlo_products(cfg)
    _sigma_in_range(cfg, args.sigma_index)
    _check_inputs(args.chunks)
    _check_output(args.output)
    out = reduce_sigma(cfg, args.sigma_index, args.chunks)
    _write(out, args.output, "float64")
    _progress(f"reduce sigma[{args.sigma_index}] = {float(out.sigma):g}: {int(out.n_realizations)} realizations, "
              f"{int(out.n_failed)} failed -> {args.output}")
    return 0


def _summarize(args, cfg):
    _monte_carlo_products(cfg)
    _check_inputs(args.products)
    _check_output(args.output)
    if cfg.sweep is not None:
        from .studies.sweep import summarize_sweep

        s = summarize_sweep(cfg, args.products)
        _write(s, args.output, "float64")
        _progress(f"sweep summary over {len(cfg.sweep.points())} points x {s.sizes['sigma']} sigma -> {args.output}")
        return 0
    from .products.summary import summarize

    s = summarize(cfg, args.products)
    _write(s, args.output, "float64")
    _progress(f"summary over {s.sizes['sigma']} sigma values -> {args.output}")
    return 0


def _figures(args, cfg):
    _check_inputs(list(args.products) + [args.summary])
    if cfg.sweep is not None:
        from .studies.sweep import sweep_figures

        sweep_figures(cfg, args.summary, args.out_dir)
        return 0
    from .figures.paper import make_figures

    make_figures(cfg, args.summary, args.products, args.out_dir)
    return 0


def _sensitivity_verb(args, cfg):
    """The checks of the sensitivity verbs: a sensitivity block; for the solver, supported options."""
    if cfg.sensitivity is None:
        raise BadInput("sensitivity: the study has no sensitivity block (configs/sensitivity.yaml has one)")
    if cfg.sensitivity.model == "solver":
        _solver_options(cfg)
    _check_output(args.output)


def _sensitivity_chunk(args, cfg):
    from .sensitivity import analysis as sensitivity

    _sensitivity_verb(args, cfg)
    try:
        blocks = sensitivity.chunk_blocks(cfg, args.chunk)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _progress(f"sensitivity chunk {args.chunk}: base samples {blocks.start}..{blocks.stop - 1}")
    try:
        ds = sensitivity.chunk_dataset(cfg, args.chunk, threads=args.threads)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _write(ds, args.output, "float64")
    _progress(f"sensitivity chunk {args.chunk}: {ds.sizes['run']} runs, {int((ds.status != 0).sum())} failed, "
              f"{ds.attrs['wall_time_s']:.1f} s -> {args.output}")
    return 0


def _sensitivity_product(args, cfg):
    from .sensitivity import analysis as sensitivity

    _sensitivity_verb(args, cfg)
    _check_inputs(args.chunks)
    if args.figure:
        _check_output(args.figure)
    try:
        ds = sensitivity.sensitivity_product(cfg, args.chunks)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _write(ds, args.output, "float64")
    if args.figure:
        sensitivity.plot_sensitivity(ds, args.figure)
    _progress(f"sensitivity indices ({ds.attrs['method']}) of {ds.sizes['input']} inputs, {ds.sizes['quantity']} "
              f"quantities -> {args.output}")
    return 0


def _serve(args, cfg):
    from .sensitivity.serve import serve, server_spec

    _one_point(args, cfg)
    _solver_options(cfg)
    if cfg.porosity is None:
        raise BadInput("porosity: the model server needs a porosity block (its input is the field's normals)")
    _sigma_in_range(cfg, args.sigma_index)
    if not 0 < args.port < 65536:
        raise BadInput(f"--port: expected 1..65535, got {args.port}")
    try:
        import umbridge  # noqa: F401
    except ImportError:
        raise BadInput("serve: the umbridge package is not installed (pip install -e \".[serve]\")") from None
    spec = server_spec(cfg, args.parameters, args.sigma_index)
    serve(cfg, args.port, spec, threads=args.threads, log=_progress)


def _mlmc_verb(args, cfg):
    """The checks of the multilevel verbs (pipeline/mlmc/runs.py)."""
    if cfg.porosity is None or cfg.mlmc is None:
        raise BadInput("porosity, mlmc: the multilevel verbs need both blocks (got null)")
    _one_point(args, cfg)
    if getattr(args, "sigma_index", None) is not None:
        _sigma_in_range(cfg, args.sigma_index)
    _check_output(args.output)


def _mlmc_level(args, cfg):
    from .mlmc import runs as mlmc_runs

    _mlmc_verb(args, cfg)
    _solver_options(cfg)
    n_levels = len(cfg.mlmc.cells)
    if not args.plain and (args.level is None or not 0 <= args.level < n_levels):
        raise BadInput(f"--level: expected 0..{n_levels - 1}, got {args.level}")
    if args.start < 0:
        raise BadInput(f"--start: expected >= 0, got {args.start}")
    ds = mlmc_runs.level_dataset(cfg, args.sigma_index, args.level, args.start, args.count, threads=args.threads,
                                 plain=args.plain)
    _write(ds, args.output, "float64")
    n_fail = int(((ds.status_fine != 0) | (ds.status_coarse != 0)).sum())
    _progress(f"mlmc sigma[{args.sigma_index}] {'plain' if args.plain else f'level {args.level}'}: samples "
              f"{args.start}..{args.start + args.count - 1}, {n_fail} failed, "
              f"{float(ds.cpu_time_fine) + float(ds.cpu_time_coarse):.1f} CPU s -> {args.output}")
    return 0


def _mlmc_plan(args, cfg):
    import yaml

    from .mlmc import runs as mlmc_runs

    _mlmc_verb(args, cfg)
    if not 0 <= args.round < cfg.mlmc.max_rounds:
        raise BadInput(f"--round: expected 0..{cfg.mlmc.max_rounds - 1}, got {args.round}")
    if (args.round == 0) != (args.previous is None):
        raise BadInput("--previous: expected a plan file exactly when --round >= 1")
    previous = None
    if args.previous is not None:
        _check_inputs([args.previous])
        previous = yaml.safe_load(Path(args.previous).read_text())
    _check_inputs(args.levels)
    try:
        plan = mlmc_runs.plan_round(cfg, args.sigma_index, args.round, previous, args.levels)
    except ValueError as e:
        raise BadInput(str(e)) from None
    for note in plan.get("notes", []):
        _progress(f"mlmc sigma[{args.sigma_index}] round {args.round}: {note}")
    tmp = Path(args.output).with_name(Path(args.output).name + ".tmp")
    tmp.write_text(yaml.safe_dump(plan, sort_keys=True))
    tmp.replace(args.output)
    _progress(f"mlmc sigma[{args.sigma_index}] round {args.round}: targets {plan['targets']}, done={plan['done']} "
              f"-> {args.output}")
    return 0


def _mlmc(args, cfg):
    from .mlmc import runs as mlmc_runs

    _mlmc_verb(args, cfg)
    _check_inputs(list(args.levels) + list(args.plain))
    if args.figure:
        _check_output(args.figure)
    try:
        ds = mlmc_runs.mlmc_product(cfg, args.levels, args.plain)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _write(ds, args.output, "float64")
    for s, sig in enumerate(ds.sigma.values):
        if not ds.converged.values[s]:
            _progress(f"mlmc sigma = {sig:g}: not converged on these samples"
                      + ("" if ds.bias_ok.values[s] else " (bias test failed at the finest level allowed)"))
    if args.figure:
        from .figures.mlmc import plot_mlmc

        plot_mlmc(args.output, args.figure)
    _progress(f"mlmc product over {ds.sizes['sigma']} sigma values -> {args.output}")
    return 0


def _rare_level(args, cfg):
    import xarray as xr

    from .rare import study as rare_study

    _rare_verb(args, cfg)
    _solver_options(cfg)
    if args.level < 0 or args.level >= cfg.rare_event.max_levels:
        raise BadInput(f"--level: expected 0..{cfg.rare_event.max_levels - 1}, got {args.level}")
    if (args.level == 0) != (args.previous is None):
        raise BadInput("--previous: expected a level file exactly when --level >= 1")
    prev = None
    if args.previous is not None:
        _check_inputs([args.previous])
        prev = xr.open_dataset(args.previous).load()
    try:
        ds = rare_study.run_level(cfg, args.sigma_index, args.level, prev, threads=args.threads)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _write(ds, args.output, "float64")
    _progress(f"rare sigma[{args.sigma_index}] level {args.level}: {int(ds.n_runs.values[-1]) if ds.sizes['level'] > args.level else 0} "
              f"runs, threshold {float(ds.threshold.values[-1]):.1f} K, stopped={ds.attrs['stopped']} -> {args.output}")
    return 0


def _rare_product(args, cfg):
    from .rare import study as rare_study

    _rare_verb(args, cfg)
    _check_inputs(args.levels)
    try:
        ds = rare_study.rare_product(cfg, args.levels)
    except ValueError as e:
        raise BadInput(str(e)) from None
    _write(ds, args.output, "float64")
    _progress(f"rare-event product over {ds.sizes['sigma']} sigma values -> {args.output}")
    return 0


def _rare_mc(args, cfg):
    from .rare import study as rare_study

    _rare_verb(args, cfg)
    if args.start < 0:
        raise BadInput(f"--start: expected >= 0, got {args.start}")
    ds = rare_study.plain_mc_dataset(cfg, args.sigma_index, args.start, args.count, threads=args.threads)
    _write(ds, args.output, "float64")
    _progress(f"rare-mc sigma[{args.sigma_index}]: {args.count} realizations, {ds.attrs['wall_time_s']:.1f} s -> {args.output}")
    return 0


def _rare_figure(args, cfg):
    from .figures.rare import plot_rare_events

    _rare_verb(args, cfg)
    _check_inputs([args.product] + list(args.mc))
    plot_rare_events(cfg, args.product, args.mc, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
