"""The quick study through a one-node SLURM cluster, for tests/test_workflow.py, started in the background.

Most of that run's wall time is waiting: SLURM starts each job and the executor plugin polls squeue at growing
intervals (profiles/slurm), while the jobs themselves are the quick study's few CPU-seconds.  So tests/conftest.py
starts it (:func:`start`) as soon as the session's tests are collected, if
``test_quick_study_on_a_slurm_cluster_is_bit_identical`` is among them; it then runs beside the other tests, and
that test waits for it (:meth:`Run.wait`) and checks what it produced.  The session's end stops a run still going
(:meth:`Run.stop`, by its own process group) and removes its folder.

Under pytest-xdist (``-n 2``) the workers collect the tests, so one of them, not known at collection, runs the
test, and a worker may end its session while the other still has tests to run.  So xdist's controller, which
lives for the whole session, starts the run once (``start(folder(uid), publish=True)``, uid the run's
``testrunuid``, which the workers know too) and stops it at its session's end; the worker that runs the test
reads the run's state from that folder (:class:`Attached`): its ``state`` file (skipped, cluster error or
running with a process id) and, once the run has ended, its ``returncode`` file.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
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


class Attached:
    """The run that xdist's controller started into ``work``, seen from the worker that runs the test: the
    same ``skip``, ``up_error``, ``work`` and :meth:`wait` as :class:`Run`; the controller stops and removes it."""

    def __init__(self, work):
        self.work = Path(work)

    def _state(self):
        try:
            kind, _, text = (self.work / "state").read_text().partition("\n")
        except OSError:
            return "up_error", f"{self.work / 'state'}: no state of the background SLURM run (not started?)"
        return kind, text

    @property
    def skip(self):
        kind, text = self._state()
        return text if kind == "skip" else None

    @property
    def up_error(self):
        kind, text = self._state()
        return text if kind == "up_error" else None

    def _returncode(self, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                return int((self.work / "returncode").read_text())
            except (OSError, ValueError):
                time.sleep(1.0)
        return None

    def wait(self):
        """(return code, stdout + stderr) of the finished run; a run over RUN_TIMEOUT is stopped first."""
        rc = self._returncode(RUN_TIMEOUT)
        if rc is None:
            pid = int(self._state()[1])
            for sig, grace in ((signal.SIGINT, 60), (signal.SIGKILL, 30)):
                try:
                    os.killpg(pid, sig)
                except ProcessLookupError:
                    pass
                rc = self._returncode(grace)
                if rc is not None:
                    break
        return rc, (self.work / "out.txt").read_text()

    def remove(self):
        """Nothing: the controller owns the run."""


def folder(uid) -> Path:
    """The folder of the run that xdist's controller starts for the test run ``uid`` (its testrunuid)."""
    return Path(tempfile.gettempdir()) / f"hotspots-slurm-study-{uid}"


def _publish(work, kind, text):
    tmp = work / "state.tmp"
    tmp.write_text(f"{kind}\n{text}")
    tmp.replace(work / "state")


def _record_returncode(proc, work):
    proc.wait()
    tmp = work / "returncode.tmp"
    tmp.write_text(str(proc.returncode))
    tmp.replace(work / "returncode")


def start(work=None, publish=False) -> Run:
    """Bring the cluster up (.ci/slurm-up.sh) and start the quick study on it with profiles/slurm, in ``work``
    (default: a new temporary folder).  ``publish``: also write the run's state into ``work`` for
    :class:`Attached` (the state now, the return code when the run ends)."""
    if work is not None:
        work = Path(work)
        work.mkdir(parents=True, exist_ok=True)
    up = subprocess.run([str(ROOT / ".ci" / "slurm-up.sh")], capture_output=True, text=True, timeout=UP_TIMEOUT)
    if up.returncode == 3:
        run = Run(skip="no SLURM cluster: " + (up.stderr.strip().splitlines() or ["slurm-up.sh exit 3"])[-1], work=work)
    elif up.returncode != 0:
        run = Run(up_error=up.stderr[-3000:] or f"slurm-up.sh exit {up.returncode}", work=work)
    else:
        run = _start_study(work or Path(tempfile.mkdtemp(prefix="hotspots-slurm-study-")))
    if publish:
        if run.skip is not None:
            _publish(work, "skip", run.skip)
        elif run.up_error is not None:
            _publish(work, "up_error", run.up_error)
        else:
            _publish(work, "running", str(run.proc.pid))
            threading.Thread(target=_record_returncode, args=(run.proc, work), daemon=True).start()
    return run


def _start_study(work: Path) -> Run:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    cmd = ["timeout", "-s", "INT", "900", sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(work), "--workflow-profile", str(ROOT / "profiles" / "slurm"),
           "--configfile", str(QUICK)]
    with open(work / "out.txt", "w") as out:
        proc = subprocess.Popen(cmd, env=env, cwd=work, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    return Run(proc=proc, work=work)
