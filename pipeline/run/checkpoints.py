"""Named points of a run where a test may act: the robustness tests inject faults there (their code is
``tests/faults.py``; docs/design.md 6, "Fault injection").  When ``HOTSPOTS_TEST_HOOKS`` is unset, as in every
real run, :func:`reach` returns at once; when it names a Python file, that file's ``at(point, **context)`` is
called at each point.  The points:

- ``"initial_state"`` (``U``: the conserved state of the batch, ``labels``: the lanes' names
  "sigma_index:realization" or "deterministic", ``cells``): before the solve;
- ``"during_write"`` (``partial``: writes half of the variables into the temporary file) and
  ``"before_rename"``: inside the atomic NetCDF writer.
"""
from __future__ import annotations

import importlib.util
import os

HOOKS_ENV = "HOTSPOTS_TEST_HOOKS"
_loaded: dict[str, object] = {}


def _hooks(path: str):
    if path not in _loaded:
        spec = importlib.util.spec_from_file_location("hotspots_test_hooks", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        _loaded[path] = module
    return _loaded[path]


def reach(point: str, **context) -> None:
    """Call the test hooks at ``point`` if ``HOTSPOTS_TEST_HOOKS`` names a file; else nothing."""
    path = os.environ.get(HOOKS_ENV)
    if path:
        _hooks(path).at(point, **context)
