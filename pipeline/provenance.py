"""Which code made an output (design.md 5): the git commit of the checkout the package runs from and whether
its tracked files were modified, the versions of the libraries the numbers depend on, and the host's CPU.

One owner for the global attributes of every NetCDF file (through :func:`pipeline.run.netcdf.global_attrs`) and
for the provenance line of every figure footer (:func:`provenance_line`).  Computed once per process; nothing
here can fail a run: without git, outside a git checkout (a wheel install), or when git is slow or refuses the
repository, the commit is "unknown".

The tree state ignores untracked files, so the results a run writes into the checkout (``results/``,
``.snakemake/``) do not change it between the jobs of one run; ``git status`` runs without taking the index lock
(``--no-optional-locks``), so concurrent jobs never contend on the index.
"""
from __future__ import annotations

import functools
import importlib.metadata
import os
import subprocess
from pathlib import Path

from .perf.machine import cpu_model

#: the checkout the package runs from (when it is one): the parent of the ``pipeline`` package
ROOT = Path(__file__).resolve().parents[1]
#: the libraries whose versions are recorded (distribution names)
LIBRARIES = ("numpy", "numba", "xarray", "netCDF4", "snakemake")
UNKNOWN = "unknown"
NOT_INSTALLED = "not installed"
#: seconds one git call may take before the commit is reported unknown
GIT_TIMEOUT_S = 10.0


def _git(*args: str) -> str | None:
    """stdout of ``git -C ROOT args`` (stripped), or None on any failure (no git, not a repository, timeout)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}  # no GIT_DIR etc. from the caller
    env.update(GIT_OPTIONAL_LOCKS="0", LC_ALL="C", GIT_TERMINAL_PROMPT="0")
    try:
        r = subprocess.run(["git", "-C", str(ROOT), *args], stdin=subprocess.DEVNULL, capture_output=True,
                           text=True, timeout=GIT_TIMEOUT_S, env=env, check=False)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def git_state() -> tuple[str, str]:
    """(commit, tree) of the checkout the package runs from: the 40-hex HEAD commit and "clean" or
    "modified" (tracked files differ from the commit; untracked files do not count); ("unknown", "unknown")
    when the package does not run from the top of a git checkout."""
    out = _git("rev-parse", "--show-toplevel", "HEAD")
    lines = out.splitlines() if out else []
    if len(lines) != 2:
        return UNKNOWN, UNKNOWN
    top, commit = lines
    try:
        if Path(top).resolve() != ROOT:  # e.g. an installed package inside some other repository
            return UNKNOWN, UNKNOWN
    except OSError:
        return UNKNOWN, UNKNOWN
    status = _git("--no-optional-locks", "status", "--porcelain", "--untracked-files=no")
    tree = UNKNOWN if status is None else ("modified" if status else "clean")
    return commit, tree


def library_versions() -> dict[str, str]:
    """{distribution name: installed version, or "not installed"} of :data:`LIBRARIES`."""
    out = {}
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = NOT_INSTALLED
    return out


@functools.cache
def provenance() -> dict[str, str]:
    """The provenance global attributes (computed once per process): ``code_commit``, ``code_tree``,
    ``software_versions``, ``host_cpu``."""
    commit, tree = git_state()
    return {
        "code_commit": commit,
        "code_tree": tree,
        "software_versions": ", ".join(f"{k} {v}" for k, v in library_versions().items()),
        "host_cpu": cpu_model(),
    }


def provenance_line(data_attrs=None) -> str:
    """The provenance of this process as one line (figure footers); with ``data_attrs`` (the global attributes
    of the file a figure draws), the commit that made the data when it is not this one."""
    p = provenance()
    line = (f"code {p['code_commit']} ({p['code_tree']} tree); {p['software_versions']}; "
            f"CPU {p['host_cpu']}")
    made = dict(data_attrs or {}).get("code_commit")
    if made is not None and made != p["code_commit"]:
        line += f"; data made by code {made} ({dict(data_attrs).get('code_tree', UNKNOWN)} tree)"
    return line
