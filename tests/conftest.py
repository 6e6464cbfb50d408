"""Shared test setup: make ``tests/`` importable so that ``reference`` (independent exact solvers) is found."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import pipeline  # noqa: E402,F401  (sets the solver-keyed Numba cache folder before numba is imported)
