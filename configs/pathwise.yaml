# Pathwise convergence of the Monte Carlo answer (physics.md 6.2, docs/finite_rate.md): the `converged`
# physics (configs/converged.yaml: the paper study under F2 at the default rate mu_acc = 0.3, ~1 mm front,
# physical beds of 100 um grains) with the same realizations on 200 / 400 / 800 cells, sigma = 0.01 and 0.05.
# Each grid takes the cell averages of the same beds, so for each realization the bed peak T_ps and the
# front-following peak are compared grid to grid: E|g_l - g_(l-1)|, Var(g_l - g_(l-1)) and their decay rates,
# and P[g > T_ig] per grid with 95 % intervals (variables pathwise_*, P_peak*, mc_* of the product).
# `hotspots convergence configs/pathwise.yaml -o pathwise.nc --figure pathwise.png` (no deterministic part);
# the 800/1600 pair on fewer realizations (the same beds): add `-s convergence.mc_cells=[800,1600]
# -s convergence.mc_realizations=5`. Cost (docs/performance.md): about 9 CPU-min for the run below and about as
# much for that 800/1600 check (about 44 CPU-s per realization at 1600 cells).
study: pathwise
preset: converged
model:
  flow: finite_rate
  order: 2
  limiter: minmod
  cfl: 0.5
  compaction: {mu_acc: 0.3, tau: null}   # the default rate (a choice: ~1 mm front, docs/finite_rate.md)
grid: {length: 0.016, cells: 800}       # replaced by each grid of mc_cells
time: {t_end: 34.0e-6, output_interval: 0.2e-6}   # the Monte Carlo runs save frames at t_h/2 only
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}
boundary:
  left:  {type: piston, velocity: 60.0}
  right: {type: wall}
porosity:
  mean: 0.8
  sigma: [0.01, 0.05]                   # replaced by convergence.mc_sigma
  field: {type: white_noise, grain_size: 1.0e-4}   # 100 um grains: the same beds on every grid
  bounds: [0.55, 0.99]
monte_carlo: {realizations: 40, chunk_size: 40, seed: 20190624, max_failed_fraction: 0.05}
analysis:
  T_ig: [600.0, 610.0, 625.0, 650.0]    # K: around the F2 front's peak (~610 K) and the bed peaks (~620-640 K)
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.0e-3}   # m: the whole F2 compaction wave (as configs/converged.yaml)
convergence:
  deterministic: false                  # the Monte Carlo part only
  mc_flows: [finite_rate]
  mc_cells: [200, 400, 800]             # + 1600: ~4x the cost of 800 per realization
  mc_sigma: [0.01, 0.05]
  mc_realizations: 40
