# Preset `converged` (docs/finite_rate.md): the paper study (configs/paper.yaml, physics.md 11)
# under the finite-rate compaction model F2 at the default rate (mu_acc = 0.3, a choice: ~1 mm front), on
# the coarsest grid that meets the mesh-convergence targets of the uniform bed (`snakemake --cores 2
# convergence`): 800 cells, whose peak hot-spot excess is within 2 % of 1600 cells' (400 cells: 4.8 %).
# 200 realizations per sigma instead of 600, to keep the study within about 45 minutes on 2 cores (a grid
# of 800 cells costs ~16x the 200-cell paper study per realization, and F2 ~1.8x F0 per cell-step).
# The bed is physical: white noise on 100 um grains (porosity.field.grain_size), not per cell, so it does not
# change with grid.cells (the paper preset's white noise per 200-cell cell does).
# NOT energy-consistent (A = 3.0e4 J/kg, as the paper preset); the rate is uncertain.
# Units SI.  `hotspots check-config configs/converged.yaml` prints every resolved key.
study: converged                  # outputs under results/converged/
preset: converged                 # recorded in every output
model:
  flow: finite_rate           # F2: finite-rate compaction (physics.md 1.3, docs/finite_rate.md)
  order: 2                    # MUSCL + SSP-RK2
  limiter: minmod
  cfl: 0.5
  star_state: isentrope       # phase states in the HLLC star regions (physics.md 4.2)
  compaction: {mu_acc: 0.3, tau: null}   # the default rate: a choice (docs/finite_rate.md)
materials:                    # stiffened gas: p = (gamma-1) rho e - gamma p_inf; T = (p+p_inf)/((gamma-1) rho cv)
  solid: {gamma: 5.5, p_inf: 3.1139e9, cv: 1212.1, rho: 1903.0}   # HMX (ECOGEN SG_HMX); cv gives T(1 bar) = 300 K
  gas:   {gamma: 1.4, p_inf: 0.0,      cv: 718.0,  rho: 1.1606}   # air at 1 bar, 300 K
configuration_energy: {A: 3.0e4, m: 1.01, n: 1.4, alpha_s0: 0.5}  # B_s(alpha_s), J/kg (physics.md 3)
grid: {length: 0.016, cells: 800}                                # 1.6 cm bed, dx = 20 um
time: {t_end: 34.0e-6, output_interval: 0.2e-6}                  # saved frames; accumulators are exact per step
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}         # alpha_s replaced by the random field below
boundary:
  left:  {type: piston, velocity: 60.0}                          # m/s
  right: {type: wall}
hotspot: {conductivity: 0.4538, profile_exponent: 5, pore_radius: 7.0e-6, energy_budget: auto}
reaction: {Z: 5.0e19, T_activation: 2.65e4, prefactor: gas_mass_fraction}
porosity:
  mean: 0.8
  sigma: [0.01, 0.02, 0.03, 0.04, 0.05]   # standard deviation of alpha_s(x, 0); CV_s = sigma/0.8
  field: {type: white_noise, grain_size: 1.0e-4}   # a physical bed: one independent draw per 100 um grain, each
                                          # cell the exact average of the grains over it, the same bed on every
                                          # grid (physics.md 6.2): the F2 front (~1 mm) spans ~10 grains
  bounds: [0.55, 0.99]                    # truncation by resampling; counts recorded
monte_carlo: {realizations: 200, chunk_size: 50, seed: 20190624, max_failed_fraction: 0.05}  # 4 chunk jobs per sigma
analysis:
  T_ig: [600.0, 650.0, 700.0, 750.0]      # K
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.0e-3}   # m: F2 front ~1 mm wide, T_ps peaks ~0.6 mm behind its middle
output: {fields: [alpha_s, p, T_ps, rate], dtype: float32}
