# Mesh-convergence study (physics.md 9.12; docs/finite_rate.md): `snakemake --cores 2 convergence`, or
# `hotspots convergence configs/convergence.yaml -o results/convergence/products/convergence.nc --jobs 2`.
# The paper preset (physics.md 11: PHYS materials, A = 3.0e4 J/kg, MUSCL + SSP-RK2), run
# - deterministically on the uniform bed (alpha_s = 0.8) at every grid of `cells`, under F0 and under F2 at
#   model.compaction.mu_acc times each of `rate_factors`, plus F2 at the configured rate on the finest grid
#   again at cfl * cfl_factor;
# - as Monte Carlo ensembles at the `mc_cells` grids, F0 and F2 at the configured rate, `mc_realizations`
#   per sigma of `mc_sigma`: the same realizations on every grid, physical beds (white noise on 100 um
#   grains, porosity.field.grain_size; each cell the exact average of the grains over it), so the
#   per-realization bed and front peaks are compared pathwise between the grids (pipeline/studies/convergence.py).
# - with the pore-shell model (hotspot.model: shell) at every grid of `shell_cells`, radial resolution of
#   `shell_nodes` and piston velocity of `shell_velocities`: its peak excess and first runaway.
# Output: results/convergence/products/convergence.nc (dims cells, flow, rate_factor; mc_cells, sigma,
# T_ig; quantity, mc_pair; shell_velocity, shell_cells, shell_nodes) and results/convergence/figures/convergence.png, pathwise.png.
study: convergence
preset: paper
model:
  flow: finite_rate           # the study runs both flows; this only selects the rate below
  order: 2
  limiter: minmod
  cfl: 0.5
  compaction: {mu_acc: 0.3, tau: null}   # the default rate (a choice: ~1 mm front, docs/finite_rate.md)
configuration_energy: {A: 3.0e4, m: 1.01, n: 1.4, alpha_s0: 0.5}
grid: {length: 0.016, cells: 200}       # replaced by each grid of the study
time: {t_end: 34.0e-6, output_interval: 0.1e-6}   # deterministic frames (the peak excess is taken over them)
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}
boundary:
  left:  {type: piston, velocity: 60.0}
  right: {type: wall}
porosity:
  mean: 0.8
  sigma: [0.01, 0.03]                   # replaced by convergence.mc_sigma
  field: {type: white_noise, grain_size: 1.0e-4}   # 100 um grains: the same beds on every grid
  bounds: [0.55, 0.99]
monte_carlo: {realizations: 200, chunk_size: 200, seed: 20190624, max_failed_fraction: 0.05}
analysis:
  T_ig: [600.0, 650.0, 700.0, 750.0]
  # front_window (m, the same on every grid, also the convergence study's): covers the whole compaction wave
  # (F2: 10-90 % width ~1 mm, T_ps peaks ~0.6 mm behind the mid-level crossing); +-0.16 mm sampled mid-front only
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.0e-3}
convergence:
  cells: [200, 400, 800, 1600]          # add 3200 for a further check (~4x the cost of 1600 per run)
  rate_factors: [0.3333333333333333, 1.0, 3.0]
  cfl_factor: 0.5
  mc_cells: [200, 400, 800]
  mc_sigma: [0.01, 0.03]
  mc_realizations: 200
  mc_flows: [kapila, finite_rate]       # the flows of the Monte Carlo part
  deterministic: true                   # false: the Monte Carlo part only (configs/pathwise.yaml)
  # the pore-shell model (hotspot.model: shell, docs/hotspot_shell.md 8), F2 at the configured rate on the uniform
  # bed: grids x radial nodes x piston velocities (60 m/s: no runaway; 140 m/s: runaway at the wall's reflection)
  shell_cells: [200, 400, 800]
  shell_nodes: [8, 16, 32]
  shell_velocities: [60.0, 140.0]
