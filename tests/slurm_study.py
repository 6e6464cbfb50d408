"""The quick study through a one-node SLURM cluster, for tests/test_workflow.py, started in the background.

Most of that run's wall time is waiting: SLURM starts each job and the executor plugin polls squeue at growing
intervals (profiles/slurm), while the jobs themselves are the quick study's few CPU-seconds.  So tests/conftest.py
starts it (:func:`start`) as soon as the session's tests are collected, if
``test_quick_study_on_a_slurm_cluster_is_bit_identical`` is among them; it then runs beside the other tests, and
that test waits for it (:meth:`Run.wait`) and checks what it produced.  The session's end stops a run still going
(:meth:`Run.stop`, by its own process group) and removes its folder.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "configs" / "quick.yaml"
#: the test that reads the run, as the end of its pytest node id
TEST = "test_workflow.py::test_quick_study_on_a_slurm_cluster_is_bit_identical"
KEY = pytest.StashKey["Run"]()
#: seconds: the cluster's start-up, then the study (the test's limits before it ran in the background)
UP_TIMEOUT, RUN_TIMEOUT = 600, 1000


class Run:
    """One background run: ``skip`` (no cluster: slurm-up.sh exit 3, with its reason) or ``up_error`` (any other
    failure to start the cluster), else the snakemake process writing into ``work``."""

    def __init__(self, skip=None, up_error=None, proc=None, work=None):
        self.skip, self.up_error, self.proc, self.work = skip, up_error, proc, work

    def wait(self):
        """(return code, stdout + stderr) of the finished run; a run over RUN_TIMEOUT is stopped first."""
        try:
            self.proc.wait(timeout=RUN_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.stop()
        return self.proc.returncode, (self.work / "out.txt").read_text()

    def stop(self):
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)  # snakemake cancels its SLURM jobs on SIGINT
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()

    def remove(self):
        self.stop()
        if self.work is not None:
            shutil.rmtree(self.work, ignore_errors=True)


def start() -> Run:
    """Bring the cluster up (.ci/slurm-up.sh) and start the quick study on it with profiles/slurm."""
    up = subprocess.run([str(ROOT / ".ci" / "slurm-up.sh")], capture_output=True, text=True, timeout=UP_TIMEOUT)
    if up.returncode == 3:
        return Run(skip="no SLURM cluster: " + (up.stderr.strip().splitlines() or ["slurm-up.sh exit 3"])[-1])
    if up.returncode != 0:
        return Run(up_error=up.stderr[-3000:] or f"slurm-up.sh exit {up.returncode}")
    work = Path(tempfile.mkdtemp(prefix="hotspots-slurm-study-"))
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    cmd = ["timeout", "-s", "INT", "900", sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(work), "--workflow-profile", str(ROOT / "profiles" / "slurm"),
           "--configfile", str(QUICK)]
    with open(work / "out.txt", "w") as out:
        proc = subprocess.Popen(cmd, env=env, cwd=work, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    return Run(proc=proc, work=work)
