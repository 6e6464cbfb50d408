"""Glue between Snakemake's ``config`` dict and the hotspots config contract (used by the Snakefile).

Snakemake parses ``--configfile`` with YAML 1.1 rules, which read ``1.0e5`` as a string; the numbers are
restored here.  ``--config set='["grid.cells=400"]'`` applies dotted overrides like ``hotspots -s``; other
``--config`` keys are merged into the study key by key, by the same rules as a study file over the
defaults (``--config time='{t_end: 2e-5}'`` keeps the study's ``time.output_interval``).

**Reruns follow what changed.**  Every rule reads a *stage file* ``<dir>/stages/<stage>.yaml``: the
resolved config, headed by a hash of (the part of the config the stage uses, the code the stage runs).  A
stage file is rewritten only when that hash changes, so Snakemake's modification time rule reruns exactly the
stages whose inputs changed.  The config part is the whole config less the keys of :data:`STAGE_IGNORES`; the
code is derived, not listed: the ``hotspots`` verbs of the rules that read the stage file and the import
closure of their handlers (:mod:`pipeline.codehash`), so the files a stage hashes follow the package layout
(``pipeline/run/`` and ``solver/`` for the chunks, ``pipeline/products/`` for reduce and summarize,
``pipeline/figures/`` for the figures, ...).
Every stage hashes ``pipeline/config.py``: its validation and defaults make the config object the stage reads
(derived quantities such as ``dx`` and the chunk count included). A change that leaves the resolved config equal (a
comment, a key set to its default value) reruns nothing; a stage whose file is not rewritten keeps the config text
it was last written with, which differs from the current one only in keys that stage does not use. Code is hashed by
content, so ``touch`` or a checkout that leaves a file's bytes alone reruns nothing.

**Sweeps.**  A config with a ``sweep`` block has one directory per point,
``results/<study>/point_<n>/`` (n in sweep order), each a complete study of its own (``config.yaml``,
``stages/``, chunks, products, summary, figures against sigma); ``results/<study>/products/summary.nc``
stacks every point's summary with one dimension per swept key, ``results/<study>/figures/`` holds the
panels against the swept key.  A study without a sweep is its own single point: ``results/<study>/``.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .codehash import code_hash
from .config import DEFAULTS_FILE, ConfigError, _merge, config_from_dict, yaml_load
from .figures.names import FIGURES, SWEEP_FIGURES, study_figures, sweep_figures_of  # noqa: F401  (re-exported)

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STUDY = Path(DEFAULTS_FILE)  # the built-in defaults (a packaged copy in a non-editable install)
DEFAULT_SENSITIVITY = ROOT / "configs" / "sensitivity.yaml"
DEFAULT_CONVERGENCE = ROOT / "configs" / "convergence.yaml"
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")

#: Config keys (dotted paths) a stage does not use; a change to only these does not rewrite its file.
STAGE_IGNORES = {
    "chunk": ("analysis.probe", "monte_carlo.max_failed_fraction", "rare_event", "sensitivity", "mlmc"),
    "reduce": ("rare_event", "sensitivity", "mlmc"),
    "summarize": ("rare_event", "sensitivity", "mlmc"),
    "figures": ("rare_event", "sensitivity", "mlmc"),
    "rare": ("sensitivity", "mlmc"),
    "sensitivity": ("rare_event", "monte_carlo.realizations", "monte_carlo.chunk_size", "mlmc"),
    # the multilevel runs set the grid, the saved fields and the frame times per level (mlmc_runs.level_config)
    "mlmc": ("monte_carlo.realizations", "monte_carlo.chunk_size", "rare_event",
             "grid.cells", "output", "time.output_interval", "sensitivity"),
}
_HEADER = "# hotspots stage {stage}: sha256 of the config part and code it uses: {digest}\n"


def _restore_numbers(v):
    if isinstance(v, dict):
        return {k: _restore_numbers(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_restore_numbers(x) for x in v]
    if isinstance(v, str) and _EXP_FLOAT.match(v.strip()):
        return float(v)
    return v


def stage_digest(cfg, stage: str) -> str:
    """Hash of the part of ``cfg`` the stage uses and of the stage's code."""
    d = cfg.to_dict()
    for path in STAGE_IGNORES[stage]:
        *head, last = path.split(".")
        sub = d
        for key in head:
            sub = sub.get(key) or {}
        if isinstance(sub, dict):
            sub.pop(last, None)
    text = yaml_dump_sorted(d)
    return hashlib.sha256((text + "\0" + _code_hash(stage)).encode()).hexdigest()


def yaml_dump_sorted(d) -> str:
    import yaml

    return yaml.safe_dump(d, sort_keys=True)


#: the environment variable through which the Snakefile hands its config to ``hotspots stage-file``
WORKFLOW_ENV = "HOTSPOTS_WORKFLOW"
DIGEST_CHARS = 16


def stage_path(directory, stage: str, digest: str) -> str:
    """``<directory>/stages/<stage>-<digest>.yaml``: the digest is in the name, so a changed config part or code
    is a new file that the rules' inputs name (and Snakemake makes, then reruns what reads it)."""
    return f"{directory}/stages/{stage}-{digest[:DIGEST_CHARS]}.yaml"


def stage_text(cfg, stage: str, digest: str) -> str:
    return _HEADER.format(stage=stage, digest=digest) + cfg.to_yaml()


@lru_cache(maxsize=None)
def _code_hash(stage: str) -> str:
    return code_hash(stage)


def convergence_digest(study_file: str) -> str:
    """Hash of (the resolved convergence study: config and ``convergence`` block, the code of its verb)."""
    from .studies.convergence import load_study

    cfg, study = load_study(study_file)
    return hashlib.sha256((cfg.to_yaml() + "\0" + yaml_dump_sorted(study) + "\0" + _code_hash("convergence"))
                          .encode()).hexdigest()


def convergence_stage(study_file: str, directory: str = "results/convergence") -> str:
    """The path of the convergence study's stage file (written by ``hotspots stage-file``): the study file's
    text under a header with :func:`convergence_digest`, so an edit of the study or of the code of
    ``hotspots convergence`` reruns the study and nothing else."""
    return stage_path(directory, "convergence", convergence_digest(study_file))


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def workflow_payload(snakemake_config: dict, default: Path, convergence: Path) -> str:
    """What ``hotspots stage-file`` needs to recompute the plan: Snakemake's config and the default studies."""
    return json.dumps({"config": snakemake_config, "default": str(default), "convergence": str(convergence)},
                      sort_keys=True, default=str)


def write_stage_file(output: str, payload: str | None) -> list[str]:
    """Write the stage file ``output`` (``<dir>/stages/<stage>-<digest>.yaml``) from the workflow ``payload``
    (:func:`workflow_payload`), with the resolved ``<dir>/config.yaml`` beside it, and remove that stage's
    older files; returns the paths written.  Raises ``BadInput`` when the payload is missing or the plan it
    gives names another file (the study or the code changed after Snakemake planned the jobs)."""
    from .errors import BadInput

    if not payload:
        raise BadInput(f"{output}: stage files are written inside a workflow ({WORKFLOW_ENV} is not set)")
    m = re.fullmatch(r"(?P<dir>.+)/stages/(?P<stage>\w+)-[0-9a-f]+\.yaml", str(output))
    if m is None:
        raise BadInput(f"{output}: expected <dir>/stages/<stage>-<digest>.yaml")
    directory, stage = m["dir"], m["stage"]
    data = json.loads(payload)
    if stage == "convergence":
        study = data["convergence"]
        digest = convergence_digest(study)
        text, people = _HEADER.format(stage=stage, digest=digest) + Path(study).read_text(), None
    else:
        p = Plan(resolved_config(data["config"], Path(data["default"])))
        cfg = _stage_owner(p, directory, stage)
        digest = stage_digest(cfg, stage)
        text, people = stage_text(cfg, stage, digest), cfg.to_yaml()
    expected = stage_path(directory, stage, digest)
    if expected != str(output):
        raise BadInput(f"{output}: the study or the code changed after the workflow was planned ({expected} now); "
                       "run snakemake again")
    _write_atomic(Path(output), text)
    written = [str(output)]
    if people is not None:
        _write_atomic(Path(directory) / "config.yaml", people)
        written.append(f"{directory}/config.yaml")
    for old in Path(directory, "stages").glob(f"{stage}-*.yaml"):
        if old.name != Path(output).name:
            old.unlink(missing_ok=True)
    return written


def _stage_owner(p: Plan, directory: str, stage: str):
    """The config whose stage file ``<directory>/stages/<stage>-*.yaml`` is: a point's, the sweep's, or the
    multilevel study's."""
    if stage == "mlmc":
        m = MlmcPlan(p)
        if directory == m.out:
            return m.cfg
    if directory == p.out and p.sweep is not None and stage in ("summarize", "figures"):
        return p.cfg
    if directory in p.by_dir:
        return p.by_dir[directory].cfg
    from .errors import BadInput

    raise BadInput(f"{directory}: not a directory of this workflow's plan")


def convergence_resources(study_file: str, threads: int) -> tuple[int, int]:
    """(mem_mb, runtime min) of the convergence study: its deterministic runs (every grid, F0 and F2 at every
    rate factor) and Monte Carlo runs (every Monte Carlo grid, flow and sigma) at the cost model's grind time;
    memory: ``threads`` of its largest Monte Carlo run at once (pipeline.perf.cost.estimate)."""
    from .perf.cost import estimate, job_cpu_seconds, queue_minutes, solve_cpu_seconds
    from .config import CONVERGENCE_FLOWS
    from .studies.convergence import deterministic_config, load_study, mc_config

    cfg, study = load_study(study_file)
    cpu = job_cpu_seconds(cfg, 0)
    if study["deterministic"]:
        for n in study["cells"]:
            for flow in CONVERGENCE_FLOWS:
                for rf in (study["rate_factors"] if flow == "finite_rate" else [1.0]):
                    cpu += solve_cpu_seconds(deterministic_config(cfg, n, flow, rf), 1)
    peak = estimate(deterministic_config(cfg, max(study["cells"]), "finite_rate", 1.0)).chunk_peak_bytes
    for n in study["mc_cells"]:
        for flow in study["mc_flows"]:
            for sg in study["mc_sigma"]:
                c = mc_config(cfg, n, flow, sg, study["mc_realizations"])
                cpu += solve_cpu_seconds(c, study["mc_realizations"])
                peak = max(peak, estimate(c).chunk_peak_bytes)
    return int(max(int(threads), 1) * peak / 2**20) + 1, queue_minutes(cpu, threads)


@dataclass
class Point:
    """One study of a (possibly one-point) sweep: its directory and resolved config."""

    dir: str
    cfg: object

    @property
    def sigmas(self) -> range:
        return range(len(self.cfg.porosity.sigma))

    @property
    def chunks(self) -> range:
        return range(self.cfg.n_chunks())


class Plan:
    """What the Snakefile wires: the points, their files, and the sweep-level files."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.out = f"results/{cfg.study}"
        self.sweep = cfg.sweep
        if cfg.sweep is None:
            self.points = [Point(self.out, cfg)]
        else:
            self.points = [Point(f"{self.out}/point_{n:03d}", p) for n, p in enumerate(cfg.points())]
        self.by_dir = {p.dir: p for p in self.points}
        self._stages: dict[tuple[str, str], str] = {}
        #: the figure files of every point and of the sweep (the keys that add figures cannot be swept, so every
        #: point has the same)
        self.figures = study_figures(cfg)
        self.sweep_figures = sweep_figures_of(cfg)

    @property
    def point_dirs(self) -> list[str]:
        return [p.dir for p in self.points]

    def stage(self, directory: str, stage: str) -> str:
        """The path of the stage file of ``stage`` for a point directory (or the sweep's, ``self.out``)."""
        key = (directory, stage)
        if key not in self._stages:
            cfg = self.cfg if directory == self.out and self.sweep is not None else self.by_dir[directory].cfg
            self._stages[key] = stage_path(directory, stage, stage_digest(cfg, stage))
        return self._stages[key]

    def chunk_files(self, pdir: str, s) -> list[str]:
        return [f"{pdir}/sigma_{s}/chunk_{c}.nc" for c in self.by_dir[pdir].chunks]

    def product_files(self, pdir: str) -> list[str]:
        return [f"{pdir}/products/sigma_{s}.nc" for s in self.by_dir[pdir].sigmas]

    def point_summaries(self) -> list[str]:
        return [f"{p.dir}/products/summary.nc" for p in self.points]

    def targets(self) -> list[str]:
        out = []
        for p in self.points:
            out.append(f"{p.dir}/products/summary.nc")
            out += [f"{p.dir}/figures/{name}" for name in self.figures]
        if self.sweep is not None:
            out.append(f"{self.out}/products/summary.nc")
            out += [f"{self.out}/figures/{name}" for name in self.sweep_figures]
        return out

    def chunk_mem_mb(self, pdir: str) -> int:
        from .perf.cost import estimate

        return int(estimate(self.by_dir[pdir].cfg).chunk_peak_bytes / 2**20) + 1

    def chunk_runtime_min(self, pdir: str) -> int:
        from .perf.cost import estimate, queue_minutes

        return queue_minutes(estimate(self.by_dir[pdir].cfg).cpu_seconds_per_chunk)

    def reduce_resources(self, pdir: str) -> tuple[int, int]:
        """(mem_mb, runtime min) of one sigma's reduce job (pipeline.perf.cost.reduce_job)."""
        from .perf.cost import reduce_job

        return reduce_job(self.by_dir[pdir].cfg)

    def products_resources(self, pdir: str) -> tuple[int, int]:
        """(mem_mb, runtime min) of the summarize and figures jobs of a point, or of the sweep (``self.out``):
        the largest point's (pipeline.perf.cost.products_job)."""
        from .perf.cost import products_job

        points = self.points if pdir == self.out and self.sweep is not None else [self.by_dir[pdir]]
        jobs = [products_job(p.cfg) for p in points]
        return max(j[0] for j in jobs) * (len(points) if len(points) > 1 else 1), max(j[1] for j in jobs)

    def rare_level_runtime_min(self, threads: int) -> int:
        """Queue limit of one subset-simulation level (rare_event.n_per_level runs of the study's config)."""
        from .perf.cost import job_cpu_seconds, queue_minutes

        cfg = self.points[0].cfg
        return queue_minutes(job_cpu_seconds(cfg, cfg.rare_event.n_per_level if cfg.rare_event else 1), threads)

    def small_job_minutes(self) -> int:
        """Queue limit of a job that runs no solver and reads small products (the fixed start-up cost)."""
        from .perf.cost import job_cpu_seconds, queue_minutes

        return queue_minutes(job_cpu_seconds(self.cfg, 0))


def merged_config(snakemake_config: dict, default: Path = DEFAULT_STUDY) -> tuple[dict, list[str]]:
    """(study dict, overrides) from Snakemake's ``config``: the default study under any --config keys,
    merged key by key."""
    raw = _restore_numbers(dict(snakemake_config))
    overrides = raw.pop("set", []) or []
    if isinstance(overrides, str):
        overrides = [overrides]
    if "study" not in raw and Path(default).resolve() != Path(DEFAULTS_FILE).resolve():
        # no --configfile: the default study under any --config keys (the built-in defaults themselves are
        # merged by config_from_dict, once)
        raw = _merge(yaml_load(Path(default).read_text()), raw)
    return raw, list(overrides)


def resolved_config(snakemake_config: dict, default: Path = DEFAULT_STUDY):
    """The Config of Snakemake's ``config`` over the study ``default``; raises ConfigError."""
    raw, overrides = merged_config(snakemake_config, default)
    return config_from_dict(raw, overrides)


def plan(snakemake_config: dict, local: bool = True, default: Path = DEFAULT_STUDY) -> Plan:
    """The workflow plan from Snakemake's ``config``.  It writes no file (a dry run, ``--lint`` and every cluster
    job parse the Snakefile too): the stage files are made by the ``stage_file`` rule, through
    ``hotspots stage-file``, which recomputes this plan from :data:`WORKFLOW_ENV`.  Exits 2 on a bad config
    (one line per error) and, when jobs run on this machine (``local``), on a chunk job that needs more memory
    than it has (a cluster's jobs are checked by ``hotspots run-chunk`` on their node)."""
    try:
        cfg = resolved_config(snakemake_config, default)
    except ConfigError as e:
        for line in e.errors:
            print(f"config error: {line}", file=sys.stderr)
        sys.exit(2)
    p = Plan(cfg)
    from .perf.cost import estimate_study

    est = estimate_study(cfg)
    if local and est.too_big():
        print(f"error: {est.too_big()}", file=sys.stderr)
        sys.exit(2)
    for line in est.lines():
        print(f"[hotspots] {line}", file=sys.stderr)
    os.environ[WORKFLOW_ENV] = workflow_payload(snakemake_config, default, DEFAULT_CONVERGENCE)
    return p


@dataclass
class SensitivityPlan:
    """What the sensitivity rules wire: the study directory, its config (None: no sensitivity study) and files."""

    dir: str
    cfg: object | None

    def stage(self, name: str = "sensitivity") -> str:
        """The path of the sensitivity stage file (a placeholder when there is no sensitivity study)."""
        if self.cfg is None:
            return f"{self.dir}/stages/{name}-none.yaml"
        return stage_path(self.dir, name, stage_digest(self.cfg, name))

    def chunk_files(self) -> list[str]:
        if self.cfg is None:
            return []
        from .sensitivity.analysis import n_chunks

        return [f"{self.dir}/sensitivity/chunk_{k}.nc" for k in range(n_chunks(self.cfg))]

    @property
    def product(self) -> str:
        return f"{self.dir}/products/sensitivity.nc"

    @property
    def figure(self) -> str:
        return f"{self.dir}/figures/sensitivity.png"

    def chunk_runtime_min(self) -> int:
        """Queue limit of one chunk job: the study's solver CPU time (sensitivity.analysis.estimate_cost) over
        its chunk jobs, plus a job's start-up."""
        from .perf.cost import job_cpu_seconds, queue_minutes
        from .sensitivity.analysis import estimate_cost

        _, _, cpu = estimate_cost(self.cfg)
        return queue_minutes(job_cpu_seconds(self.cfg, 0) + cpu / max(len(self.chunk_files()), 1))

    def small_job_minutes(self) -> int:
        """Queue limit of the product job (no solver runs)."""
        from .perf.cost import job_cpu_seconds, queue_minutes

        return queue_minutes(job_cpu_seconds(self.cfg, 0))

    def warm(self) -> list[str]:
        """The warm-up stamp the chunk jobs wait for (the solver model only)."""
        solver = self.cfg is not None and self.cfg.sensitivity.model == "solver"
        return [f"{self.dir}/.numba_warm_sensitivity"] if solver else []


def sensitivity_requested(argv) -> bool:
    """Whether the command line ``argv`` asks Snakemake for the sensitivity target or its files, or runs one of its
    jobs (a cluster job's own invocation, ``--target-jobs sensitivity_chunk:k=0``).  Snakemake parses the Snakefile
    before it records its targets, so the Snakefile reads them here from the command line."""
    for arg in argv[1:]:
        word = str(arg).strip("'\" ")
        if (word == "sensitivity" or word.split(":")[0].startswith("sensitivity_")
                or word.endswith(("/products/sensitivity.nc", "/figures/sensitivity.png"))):
            return True
    return False


def sensitivity_plan(p: Plan, requested: bool) -> SensitivityPlan:
    """The sensitivity study of the plan ``p`` (its study's ``sensitivity`` block).  When ``requested`` its cost is
    printed, and a study without the block exits 2 with one line."""
    if p.sweep is not None or p.cfg.sensitivity is None:
        if requested:
            print(f"error: sensitivity: the study {p.cfg.study!r} has no sensitivity block (configs/sensitivity.yaml "
                  "has one)", file=sys.stderr)
            sys.exit(2)
        return SensitivityPlan(p.out, None)
    plan_ = SensitivityPlan(p.out, p.cfg)  # its stage file is written with the study's (Plan.write_files)
    if requested:
        from .sensitivity.analysis import estimate_cost

        runs, batches, cpu = estimate_cost(plan_.cfg)
        print(f"[hotspots] sensitivity {plan_.cfg.study}: {runs} runs in {len(plan_.chunk_files())} chunk jobs, "
              f"{batches} solver batches of VECTOR_LANES lanes, about {cpu:.3g} CPU-s ({cpu / 3600:.3g} CPU-h) at the "
              "grind time of the cost line above",
              file=sys.stderr)
    return plan_


# ----------------------------------------------------------------------------------------------------
# Multilevel Monte Carlo (pipeline/mlmc/runs.py): `snakemake --cores 2 mlmc`
# ----------------------------------------------------------------------------------------------------

#: The multilevel study when the selected study has no ``mlmc`` block.
DEFAULT_MLMC_STUDY = ROOT / "configs" / "mlmc.yaml"


class MlmcPlan:
    """The multilevel study the Snakefile wires: the selected study if it has an ``mlmc`` block, else
    configs/mlmc.yaml; its directory, stage file, sigma indices, rounds and the files of a round's plan."""

    def __init__(self, p: Plan):
        cfg = p.cfg if p.sweep is None and p.cfg.mlmc is not None else None
        if cfg is None:
            try:
                cfg = config_from_dict(yaml_load(DEFAULT_MLMC_STUDY.read_text()))
            except ConfigError as e:
                for line in e.errors:
                    print(f"config error: {DEFAULT_MLMC_STUDY.name}: {line}", file=sys.stderr)
                sys.exit(2)
        self.cfg = cfg
        self.out = f"results/{cfg.study}"
        self._stage = stage_path(self.out, "mlmc", stage_digest(cfg, "mlmc"))
        self.sigmas = range(len(cfg.porosity.sigma))
        self.rounds = cfg.mlmc.max_rounds

    def stage(self, name: str = "mlmc") -> str:
        """The path of the multilevel study's stage file."""
        return self._stage

    def plan_files(self, plan_path: str) -> list[str]:
        """The level files the plan at ``plan_path`` (an existing round file) asks for."""
        import yaml

        from .mlmc.runs import plan_files

        return plan_files(self.out, yaml.safe_load(Path(plan_path).read_text()))

    def small_job_minutes(self) -> int:
        """Queue limit of a round's plan and of the product (no solver runs)."""
        from .perf.cost import job_cpu_seconds, queue_minutes

        return queue_minutes(job_cpu_seconds(self.cfg, 0))

    def level_runtime_min(self, level: int, count: int) -> int:
        """A generous queue limit for one level file (both grids), from the cost model's steps and grind time."""
        from .mlmc.runs import level_config
        from .perf.cost import job_cpu_seconds, queue_minutes, solve_cpu_seconds

        cpu = job_cpu_seconds(self.cfg, 0)
        for lv in range(max(level - 1, 0), level + 1):
            cpu += solve_cpu_seconds(level_config(self.cfg, lv), count)
        return queue_minutes(cpu)
