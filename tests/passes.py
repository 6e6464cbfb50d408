"""The shell and material arguments of solver.hotspot_pass.hotspot_step for tests that call the pass directly,
built as the time loop builds them (solver.integrate.shell_model)."""
import numpy as np

from solver.hotspot_pass import shell_rows
from solver.integrate import shell_model
from solver.shell import shell_buffers
from solver.state import SHELL_RECORD_ROWS


def shell_arguments(prm, nx, nl, n_T):
    """(theta, material, record, grid, shell params, scratch, lane rows, shell rows) for a block of nx cells and
    nl lanes: cold shells, zero material accumulators, an empty runaway record."""
    grid, sprm = shell_model(prm)
    scratch, lane = shell_buffers(grid.shape[1], nl)
    record = np.zeros((SHELL_RECORD_ROWS, nl))
    record[0] = np.nan
    return (np.zeros((grid.shape[1], nx, nl)), np.zeros((n_T + 2, nx, nl)), record, grid, sprm, scratch, lane,
            shell_rows(nl))
