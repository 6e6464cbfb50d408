"""The CF checker (IOOS compliance-checker, CF 1.10) as the tests run it: the findings of one file, by priority.

The checker recomputes lists such as a file's auxiliary coordinate variables from scratch for every variable it
checks (the ``get_*(nc)`` functions of ``compliance_checker.cf.util``), which makes one file cost time quadratic
in its number of variables: about a minute for a per-sigma product of some 120 variables.  While one file is
checked, :func:`findings` memoizes those functions of the open dataset alone (each call gets its own copy of
the answer).  They read the attributes of a file the checker opened read-only, so the memo changes no finding;
``tests/test_cf_compliance.py`` checks that on a broken file (the same findings as the plain checker).
"""
from __future__ import annotations

import copy
import json
from contextlib import contextmanager
from pathlib import Path

PRIORITIES = ("high_priorities", "medium_priorities", "low_priorities")
#: the compliance_checker.cf.util functions of the dataset alone that the CF checks call once per variable
DATASET_FUNCTIONS = ("get_coordinate_variables", "get_auxiliary_coordinate_variables", "get_axis_variables",
                     "get_time_variables", "get_time_variable", "get_bounds_variables",
                     "get_cell_boundary_variables", "get_cell_boundary_map", "get_latitude_variables",
                     "get_longitude_variables", "get_true_latitude_variables", "get_true_longitude_variables",
                     "get_lat_variable", "get_lon_variable", "get_z_variable", "get_z_variables",
                     "get_geophysical_variables", "get_grid_mapping_variables", "get_flag_variables")


@contextmanager
def memoized_dataset_functions():
    """Within the block, each of DATASET_FUNCTIONS computes its answer once per open dataset."""
    from compliance_checker.cf import util

    originals = {name: getattr(util, name) for name in DATASET_FUNCTIONS}
    memo: dict = {}

    def wrap(name, fn):
        def memoized(nc):
            key = (name, id(nc))
            if key not in memo:
                memo[key] = (nc, fn(nc))  # nc kept alive: its id is not reused while the memo lives
            return copy.deepcopy(memo[key][1])
        return memoized

    for name, fn in originals.items():
        setattr(util, name, wrap(name, fn))
    try:
        yield
    finally:
        for name, fn in originals.items():
            setattr(util, name, fn)
        memo.clear()


def report(path, tmp_path, memoize=True) -> dict:
    """The checker's JSON report of ``path`` (CF 1.10, every check), written under ``tmp_path``."""
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite().load_all_available_checkers()
    out = Path(tmp_path) / (Path(path).name + ".json")
    if memoize:
        with memoized_dataset_functions():
            ComplianceChecker.run_checker(str(path), ["cf:1.10"], 0, "normal", output_filename=str(out),
                                          output_format="json")
    else:
        ComplianceChecker.run_checker(str(path), ["cf:1.10"], 0, "normal", output_filename=str(out),
                                      output_format="json")
    return json.loads(out.read_text())["cf:1.10"]


def findings(path, tmp_path, priorities=PRIORITIES, memoize=True) -> list[str]:
    """Every message of the given priorities, as ``"<priority>: <message>"``."""
    r = report(path, tmp_path, memoize)
    return [f"{level}: {m}" for level in priorities for p in r.get(level, []) for m in p["msgs"]]
