"""Shared test setup: make ``tests/`` importable so that ``reference`` (independent exact solvers) is found, and
point the run's checkpoints at the fault-injection hooks (tests/faults.py; inert unless a test sets one of their
environment variables), for this process and every subprocess a test starts.  When the SLURM workflow test is
among the collected tests, its study starts in the background here (tests/slurm_study.py) and runs beside the
other tests; the session's end stops it if it is still running.  Under pytest-xdist the controller starts it
(one run for all workers) and the worker that runs the test reads it (tests/slurm_study.py).

(The solver-keyed Numba cache folder needs no setup here: ``import solver`` sets it, solver/numba_setup.py.)
"""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("HOTSPOTS_TEST_HOOKS", os.path.join(os.path.dirname(os.path.abspath(__file__)), "faults.py"))

import slurm_study  # noqa: E402  (needs tests/ on sys.path)


def _node_id(nodeid):
    """A test's node id without the ``@group`` that pytest-xdist's loadgroup appends."""
    return nodeid.rsplit("@", 1)[0] if "@" in nodeid else nodeid


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """For pytest-xdist's ``--dist loadgroup``: a test that uses a module- or class-scoped fixture (a study the
    module's tests share, e.g. test_workflow.py's quick_study) is grouped with its module, so one worker runs the
    whole module and the fixture once; every other test is scheduled alone.  Only in an xdist worker (tryfirst:
    xdist reads the mark in its own hook)."""
    if not hasattr(config, "workerinput"):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        if any(d.scope in ("module", "class", "package") for defs in info.name2fixturedefs.values() for d in defs):
            item.add_marker(pytest.mark.xdist_group(name=item.nodeid.split("::", 1)[0]))


def pytest_collection_finish(session):
    """After selection (-k, -m, node ids): start the SLURM study if its test will run; in an xdist worker, attach
    to the run its controller starts."""
    if session.config.option.collectonly:
        return
    if any(_node_id(item.nodeid).endswith(slurm_study.TEST) for item in session.items):
        worker = getattr(session.config, "workerinput", None)
        if worker is None:
            session.config.stash[slurm_study.KEY] = slurm_study.start()
        else:
            session.config.stash[slurm_study.KEY] = slurm_study.Attached(slurm_study.folder(worker["testrunuid"]))


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids):
    """xdist's controller, once per worker before any test is scheduled: start the SLURM study once, into the
    folder the workers derive from the test run's id."""
    config = node.config
    if config.option.collectonly or slurm_study.KEY in config.stash:
        return
    if any(_node_id(i).endswith(slurm_study.TEST) for i in ids):
        work = slurm_study.folder(node.workerinput["testrunuid"])
        config.stash[slurm_study.KEY] = slurm_study.start(work, publish=True)


def pytest_sessionfinish(session):
    run = session.config.stash.get(slurm_study.KEY, None)
    if run is not None:
        run.remove()
