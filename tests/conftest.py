"""Shared test setup: make ``tests/`` importable so that ``reference`` (independent exact solvers) is found, and
point the run's checkpoints at the fault-injection hooks (tests/faults.py; inert unless a test sets one of their
environment variables), for this process and every subprocess a test starts.  When the SLURM workflow test is
among the collected tests, its study starts in the background here (tests/slurm_study.py) and runs beside the
other tests; the session's end stops it if it is still running.

(The solver-keyed Numba cache folder needs no setup here: ``import solver`` sets it, solver/numba_setup.py.)
"""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("HOTSPOTS_TEST_HOOKS", os.path.join(os.path.dirname(os.path.abspath(__file__)), "faults.py"))

import slurm_study  # noqa: E402  (needs tests/ on sys.path)


def pytest_collection_finish(session):
    """After selection (-k, -m, node ids): start the SLURM study if its test will run."""
    if session.config.option.collectonly:
        return
    if any(item.nodeid.endswith(slurm_study.TEST) for item in session.items):
        session.config.stash[slurm_study.KEY] = slurm_study.start()


def pytest_sessionfinish(session):
    run = session.config.stash.get(slurm_study.KEY, None)
    if run is not None:
        run.remove()
