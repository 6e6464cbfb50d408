# Multilevel Monte Carlo over grids (pipeline/mlmc/estimators.py, runs.py; `snakemake --cores 2 mlmc`): the physics of
# the `converged` preset (configs/converged.yaml: F2 at the default rate, A = 3.0e4 J/kg, NOT energy-consistent)
# on coarse levels of 100 / 200 / 400 cells, two sigma values.  Each sample of level l >= 1 is one physical bed
# (100 um grains) averaged onto grids l and l-1 and solved on both.  Small on purpose (a few CPU-minutes): the converged targets (1600
# cells) are the same block with more levels.  Units SI.  `hotspots check-config configs/mlmc.yaml`.
study: mlmc                       # outputs under results/mlmc/
preset: converged                 # the physics of the converged preset
model:
  flow: finite_rate           # F2: finite-rate compaction (docs/finite_rate.md)
  compaction: {mu_acc: 0.3, tau: null}
porosity:
  mean: 0.8
  sigma: [0.01, 0.05]
  field: {type: white_noise, grain_size: 1.0e-4}   # a physical bed (100 um grains, as the converged preset):
                                          # every level's grid takes the exact cell averages of the same bed
  bounds: [0.55, 0.99]
analysis:
  T_ig: [600.0, 650.0, 700.0, 750.0]
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.0e-3}   # m: F2 front ~1 mm wide
mlmc:
  cells: [100, 200, 400]          # level grids, each twice the previous
  start_levels: 3                 # levels 0..2 start with initial_samples each (Giles: L = 2)
  initial_samples: 20
  quantities:                     # target RMSE of the expectations, in the quantity's units
    peak_T_ps: 3.0                # K
    front_probe: 3.0              # K
  exceedance:                     # target RMSE of P[g > T] at the thresholds
    front_probe: 0.08
  thresholds: [600.0, 650.0]      # K
  smoothing: {width: 20.0, rate: 1.0}   # K at level 0, halved per level
  chunk_size: 50                  # samples per job (a job's start-up costs a few CPU-s)
  max_rounds: 5
  seed: null                      # null = monte_carlo.seed (spawn keys distinct from plain Monte Carlo)
