"""hotspots solver: pure numerics (numpy, numba, math only)."""
