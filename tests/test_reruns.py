"""Reruns follow what changed (docs/design.md 6): Snakemake dry runs after each kind of change to a finished study.

A tiny study runs once in a copy of the repository (so that code can be edited); each case then copies
that finished state (mtimes and Snakemake's metadata kept), makes one change and asks ``snakemake -n``
which rules would run.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.config import DEFAULTS, load_config
from pipeline.workflow import merged_config

ROOT = Path(__file__).resolve().parents[1]
TINY = """\
# a tiny study for the rerun tests: one job per stage
study: tiny
grid: {length: 0.016, cells: 40}
time: {t_end: 34.0e-6, output_interval: 2.0e-6}
porosity: {mean: 0.8, sigma: [0.05], field: {type: white_noise}, bounds: [0.55, 0.99]}
monte_carlo: {realizations: 2, chunk_size: 2, seed: 20190624, max_failed_fraction: 0.05}
"""
STAGES = {"warmup", "chunk", "reduce", "summarize", "figures"}


def _copy_repo(dst):
    for name in ("Snakefile", "rules", "pipeline", "solver", "configs"):
        src = ROOT / name
        if not src.exists():
            continue
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dst / name)


def _snakemake(repo, work, *extra, extra_env=None):
    env = dict(os.environ, **(extra_env or {}))
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    if repo != ROOT:
        env["PYTHONPATH"] = str(repo)  # the Snakefile imports this copy of the code
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(repo / "Snakefile"), "--directory", str(work),
           "--cores", "2", "--configfile", str(work / "tiny.yaml"), *extra]
    # cwd: `python -m` puts the working directory first on sys.path
    return subprocess.run(cmd, env=env, cwd=work, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The tiny study run with this repository's code (its warm Numba cache); stage digests depend on the
    code's content and relative paths only, so a copy of the repository sees the same state."""
    work = tmp_path_factory.mktemp("reruns") / "work"
    work.mkdir()
    (work / "tiny.yaml").write_text(TINY)
    # every job's stderr (its log) lists the modules it imported: test_a_stage_hashes_every_module_its_jobs_import
    r = _snakemake(ROOT, work, extra_env={"PYTHONPROFILEIMPORTTIME": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    return work


def _case(finished, tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _copy_repo(repo)
    shutil.copytree(finished, tmp_path / "work")  # copy2: mtimes and Snakemake's metadata kept
    return repo, tmp_path / "work"


def _would_run(repo, work, *extra) -> set:
    r = _snakemake(repo, work, "-n", *extra)
    assert r.returncode == 0, r.stderr[-3000:]
    text = r.stdout + r.stderr
    if "Nothing to be done" in text:
        return set()
    stats = text.split("Job stats:", 1)[1]
    return {m.group(1) for m in re.finditer(r"^(\w+)\s+\d+\s*$", stats, re.M)} & STAGES


def test_comment_in_the_study_yaml_reruns_nothing(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    with open(work / "tiny.yaml", "a") as fh:
        fh.write("# a comment added later\n")
    assert _would_run(repo, work) == set()


def test_key_set_to_its_default_value_reruns_nothing(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    assert _would_run(repo, work, "--config", "set=[\"model.cfl=0.5\"]") == set()


def test_probe_time_reruns_reduce_summary_figures_but_no_chunk(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    assert _would_run(repo, work, "--config", "set=[\"analysis.probe.t=1.5e-5\"]") == {
        "reduce", "summarize", "figures"}


def test_grid_cells_reruns_chunks(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    assert _would_run(repo, work, "--config", "set=[\"grid.cells=44\"]") == STAGES


def test_threshold_reruns_chunks(finished, tmp_path):
    """T_ig is used by the solver's exact accumulators, so it belongs to the chunk stage."""
    repo, work = _case(finished, tmp_path)
    assert "chunk" in _would_run(repo, work, "--config", "set=[\"analysis.T_ig=[600.0, 700.0]\"]")


def test_solver_edit_reruns_chunks(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    with open(repo / "solver" / "eos.py", "a") as fh:
        fh.write("# an edit\n")
    assert _would_run(repo, work) == STAGES


def test_touch_without_edit_reruns_nothing(finished, tmp_path):
    """Code is hashed by content: a new mtime alone (a checkout, `touch`) is not a change."""
    repo, work = _case(finished, tmp_path)
    (repo / "solver" / "eos.py").touch()
    assert _would_run(repo, work) == set()


def test_figures_edit_reruns_only_figures(finished, tmp_path):
    repo, work = _case(finished, tmp_path)
    with open(repo / "pipeline" / "figures" / "paper.py", "a") as fh:
        fh.write("# an edit\n")
    assert _would_run(repo, work) == {"figures"}


def test_config_code_edit_reruns_every_stage(finished, tmp_path):
    """pipeline/config.py (validation, defaults, derived quantities) makes the config every stage reads."""
    repo, work = _case(finished, tmp_path)
    with open(repo / "pipeline" / "config.py", "a") as fh:
        fh.write("# an edit\n")
    assert _would_run(repo, work) == STAGES


def test_a_dry_run_after_a_change_writes_nothing(finished, tmp_path):
    """Parsing the Snakefile (a dry run, --lint, every cluster job) writes no file: after a code edit that
    changes every stage's digest, `snakemake -n` lists the reruns and leaves the results folder as it was."""
    repo, work = _case(finished, tmp_path)
    with open(repo / "pipeline" / "config.py", "a") as fh:
        fh.write("# an edit\n")

    def files():
        return {p.relative_to(work).as_posix(): p.stat().st_mtime_ns for p in (work / "results").rglob("*")}

    before = files()
    assert _would_run(repo, work) == STAGES
    assert files() == before


def test_config_code_edit_changes_every_stage_hash(tmp_path):
    """The same without Snakemake: the code hash of every stage covers pipeline/config.py, an edit of
    pipeline/figures/paper.py changes the figures' hash only, and an edit of one verb's handler in
    pipeline/cli.py changes the hash of the stage that runs that verb only."""
    from pipeline.codehash import code_hash, stage_verbs

    _copy_repo(tmp_path)
    stages = stage_verbs(ROOT)
    assert {"chunk", "reduce", "summarize", "figures", "rare", "sensitivity", "mlmc", "convergence"} <= set(stages)
    before = {s: code_hash(s, tmp_path) for s in stages}
    assert before == {s: code_hash(s, ROOT) for s in stages}  # content and relative paths only
    with open(tmp_path / "pipeline" / "figures" / "paper.py", "a") as fh:
        fh.write("# an edit\n")
    assert {s for s in stages if code_hash(s, tmp_path) != before[s]} == {"figures"}
    after_figures = {s: code_hash(s, tmp_path) for s in stages}
    cli = tmp_path / "pipeline" / "cli.py"
    text = cli.read_text()
    assert text.count("def _reduce(args, cfg):\n") == 1
    cli.write_text(text.replace("def _reduce(args, cfg):\n", "def _reduce(args, cfg):\n    pass  # an edit\n"))
    assert {s for s in stages if code_hash(s, tmp_path) != after_figures[s]} == {"reduce"}
    with open(tmp_path / "pipeline" / "config.py", "a") as fh:
        fh.write("# an edit\n")
    assert all(code_hash(s, tmp_path) != after_figures[s] for s in stages)


_IMPORTED = re.compile(r"^import time:\s+\d+\s+\|\s+\d+\s+\|\s+(\S+)\s*$", re.M)
#: the tiny study's log files, by the stage whose file their rule reads
STAGE_LOGS = {"chunk": ("warmup.log", "chunk_s0_c0.log"), "reduce": ("reduce_s0.log",),
              "summarize": ("summarize.log",), "figures": ("figures.log",)}


@pytest.mark.parametrize("stage", list(STAGE_LOGS))
def test_a_stage_hashes_every_module_its_jobs_import(finished, stage):
    """What a job really imported (Python's -X importtime list, in the job's log) is within the files the
    stage hashes: a module reached through an import the static closure misses (a new verb helper, a dynamic
    import, a file moved to another package) fails here."""
    from pipeline.codehash import code_files

    hashed = set(code_files(stage))
    for log in STAGE_LOGS[stage]:
        text = (finished / "results" / "tiny" / "logs" / log).read_text()
        names = {m.strip() for m in _IMPORTED.findall(text)}
        ours = {n for n in names if n.split(".")[0] in ("pipeline", "solver")}
        assert "pipeline.config" in ours and len(ours) > 5, log  # the log did list the imports
        files = set()
        for n in ours:
            base = ROOT.joinpath(*n.split("."))
            files.add((base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py")
                      .relative_to(ROOT).as_posix())
        assert files <= hashed, f"stage {stage} ({log}): imported but not hashed: {sorted(files - hashed)}"


# ------------------------------------------------------------------------------------------------
# --config merges key by key, over the study (design.md 3: a shallow merge would reset the sibling keys)
# ------------------------------------------------------------------------------------------------


def test_config_block_merges_into_the_default_study():
    """Without a study file the built-in defaults are the study: merged once, by the config loader."""
    from pipeline.workflow import resolved_config

    raw, overrides = merged_config({"time": {"t_end": 2e-5}})
    assert raw == {"time": {"t_end": 2e-5}} and overrides == []  # the defaults are not merged a second time here
    cfg = resolved_config({"time": {"t_end": 3e-5}})
    assert cfg.time.t_end == 3e-5 and cfg.time.output_interval == DEFAULTS["time"]["output_interval"]
    assert cfg.to_dict()["monte_carlo"] == DEFAULTS["monte_carlo"]


def test_config_block_merges_into_a_study_file(tmp_path):
    """Snakemake merges --config into --configfile itself; what reaches pipeline.workflow keeps the file's
    output_interval, and the resolved config does too."""
    from pipeline.config import config_from_dict, yaml_load

    quick = yaml_load((ROOT / "configs" / "quick.yaml").read_text())
    quick["time"]["t_end"] = 2e-5  # what Snakemake's deep update of --config time='{t_end: 2e-5}' gives
    raw, _ = merged_config(quick)
    cfg = config_from_dict(raw, ["analysis.probe.t=1e-5"])
    assert cfg.time.output_interval == load_config(ROOT / "configs" / "quick.yaml").time.output_interval


def test_stage_file_verb_writes_the_planned_file_and_refuses_a_stale_name(tmp_path, monkeypatch, capsys):
    """`hotspots stage-file` (the stage_file rule): outside a workflow, or when the name's digest is not the one the
    plan gives now, exit 2 with one line and nothing written; with the planned name, the file whose header carries
    the full digest, the resolved config.yaml beside it, and the stage's older files removed."""
    from pipeline.cli import main
    from pipeline.config import yaml_load
    from pipeline.workflow import (DEFAULT_CONVERGENCE, DEFAULT_STUDY, WORKFLOW_ENV, Plan, resolved_config,
                                   stage_digest, workflow_payload)

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv(WORKFLOW_ENV, raising=False)
    smk_config = yaml_load((ROOT / "configs" / "quick.yaml").read_text())
    stale = "results/quick/stages/reduce-0123456789abcdef.yaml"
    assert main(["stage-file", "-o", stale]) == 2
    assert capsys.readouterr().err.strip().startswith("error:") and not (tmp_path / "results").exists()

    monkeypatch.setenv(WORKFLOW_ENV, workflow_payload(smk_config, DEFAULT_STUDY, DEFAULT_CONVERGENCE))
    assert main(["stage-file", "-o", stale]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "changed after the workflow was planned" in err[0]
    assert not (tmp_path / stale).exists()

    cfg = resolved_config(smk_config)
    planned = Plan(cfg).stage("results/quick", "reduce")
    (tmp_path / stale).parent.mkdir(parents=True)
    (tmp_path / stale).write_text("an older stage file\n")
    assert main(["stage-file", "-o", planned]) == 0
    text = (tmp_path / planned).read_text()
    assert text.splitlines()[0].endswith(stage_digest(cfg, "reduce"))
    assert planned.endswith(f"-{stage_digest(cfg, 'reduce')[:16]}.yaml")
    assert load_config(tmp_path / planned) == cfg
    assert load_config(tmp_path / "results" / "quick" / "config.yaml") == cfg
    assert not (tmp_path / stale).exists()
