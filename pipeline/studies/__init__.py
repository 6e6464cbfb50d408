"""Studies built from ordinary runs: the mesh-convergence study and the stacked summaries of sweeps."""
