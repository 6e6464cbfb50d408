# Multilevel Monte Carlo to the converged target (pipeline/mlmc/estimators.py, runs.py): the physics of the
# `converged` preset (configs/converged.yaml: F2 at the default rate, A = 3.0e4 J/kg, NOT energy-consistent),
# physical beds of 100 um grains, ONE sigma, levels 100 / 200 / 400 / 800 / 1600 cells.  The estimate is of the
# 1600-cell expectation: mlmc.cells stops there, so no level is ever added beyond it (the bias test, which
# measures the distance to the grid limit, is reported, bias_ok, not acted on).  Each sample of level l >= 1 is
# one bed averaged onto grids l and l-1 and solved on both.  The target RMSEs are those of N plain 1600-cell
# realizations, from a measured plain sample (docs/performance.md, "Multilevel Monte Carlo at 1600 cells"):
# the allocation spends eps^2/2 on the sampling variance, and the estimate of the 1600-cell expectation has no
# bias, so eps = sqrt(2 V / N) gives the sampling variance V / N of N plain runs.  Units SI.
# `hotspots check-config configs/mlmc_target.yaml`; the plain sample:
# `hotspots mlmc-level configs/mlmc_target.yaml --sigma-index 0 --plain --start 0 --count 16 -o plain.nc`.
study: mlmc_target                # outputs under results/mlmc_target/
preset: converged                 # the physics of the converged preset
model:
  flow: finite_rate               # F2: finite-rate compaction (docs/finite_rate.md)
  compaction: {mu_acc: 0.3, tau: null}   # the default rate
porosity:
  mean: 0.8
  sigma: [0.03]                   # one sigma, between the pathwise study's 0.01 and 0.05
  field: {type: white_noise, grain_size: 1.0e-4}   # a physical bed (100 um grains, as the converged preset):
                                          # every level's grid takes the exact cell averages of the same bed
  bounds: [0.55, 0.99]
analysis:
  T_ig: [600.0, 610.0, 625.0, 650.0]    # K: around the F2 front's peak (~610 K) and the bed peaks (configs/pathwise.yaml)
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.0e-3}   # m: F2 front ~1 mm wide
mlmc:
  cells: [100, 200, 400, 800, 1600]   # level grids, each twice the previous; the finest is the target grid
  start_levels: 5                 # every level from round 0: the target is the 1600-cell expectation
  initial_samples: 8              # N0 per level in round 0 (a whole vector of 8 lanes: a batch pads to 8)
  quantities:                     # target RMSE of the expectations, in the quantity's units
    peak_T_ps: 3.50               # K: sqrt(2 V / N), V = 153.2 K2 (16 plain runs), N = 25 (600: 0.715 K; see the docs)
    front_probe: 50.0             # K: loose, a by-product (its own allocation is derived from the level data)
  exceedance:                     # target RMSE of P[g > T] at the thresholds
    front_probe: 0.5              # loose, a by-product (its own allocation is derived from the level data)
  thresholds: null                # analysis.T_ig
  smoothing: {width: 20.0, rate: 1.0}   # K at level 0, halved per level (1.25 K at 1600 cells)
  chunk_size: 200                 # samples per job: few jobs on the cheap levels (a job's start-up costs 4-9 CPU-s)
  max_rounds: 6
  seed: null                      # null = monte_carlo.seed (spawn keys distinct from plain Monte Carlo)
