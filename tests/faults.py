"""Fault injection for the robustness tests (docs/design.md 6, "Fault injection"), loaded by the run's
checkpoints (pipeline/run/checkpoints.py) when ``HOTSPOTS_TEST_HOOKS`` names this file (tests/conftest.py sets
it for the whole suite and its subprocesses).  Nothing here acts unless one of two environment variables is set:

- ``HOTSPOTS_INJECT_FAILURE="1:7,0:3,deterministic"`` names (sigma_index:realization) pairs, or deterministic
  runs, whose initial state is made inadmissible (alpha_s = 1.5 in the middle cell), which the solver must stop
  with a status code;
- ``HOTSPOTS_INJECT_KILL="during_write"`` or ``"before_rename"`` makes the atomic NetCDF writer's process kill
  itself (SIGKILL, no clean-up runs) with half of the variables in the temporary file, or with the whole file
  written but not renamed.
"""
from __future__ import annotations

import os
import signal

from solver import state as S

INJECT_ENV = "HOTSPOTS_INJECT_FAILURE"
KILL_ENV = "HOTSPOTS_INJECT_KILL"


def injected(label) -> bool:
    """Whether HOTSPOTS_INJECT_FAILURE names ``label`` ("sigma_index:realization" or "deterministic")."""
    return label in {s.strip() for s in os.environ.get(INJECT_ENV, "").split(",") if s.strip()}


def at(point, **context) -> None:
    """The hook the run's checkpoints call (pipeline.run.checkpoints.reach)."""
    if point == "initial_state":
        U, cells = context["U"], context["cells"]
        for k, label in enumerate(context["labels"] or []):
            if injected(label):
                U[S.A_S, S.NG + cells // 2, k] = 1.5  # alpha_s outside (0, 1): the solver must stop it
    elif os.environ.get(KILL_ENV, "") == point:
        if point == "during_write":
            context["partial"]()  # a partial file: half of the variables
        os.kill(os.getpid(), signal.SIGKILL)
