"""Shared test setup: make ``tests/`` importable so that ``reference`` (independent exact solvers) is found, and
point the run's checkpoints at the fault-injection hooks (tests/faults.py; inert unless a test sets one of their
environment variables), for this process and every subprocess a test starts.

(The solver-keyed Numba cache folder needs no setup here: ``import solver`` sets it, solver/numba_setup.py.)
"""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault("HOTSPOTS_TEST_HOOKS", os.path.join(os.path.dirname(os.path.abspath(__file__)), "faults.py"))
