"""Shared test setup: make ``tests/`` importable so that ``reference`` (independent exact solvers) is found."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
