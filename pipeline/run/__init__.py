"""One run or one Monte Carlo chunk: config -> solver inputs, random beds, the solve, the energy audit, the NetCDF schema and writer (the `chunk` stage)."""
