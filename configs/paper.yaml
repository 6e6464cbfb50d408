# The paper's study (Bakarji & Tartakovsky 2019), preset `paper` (physics.md 11): PHYS equations of state and
# initial state, Kapila flow (F0), MUSCL + SSP-RK2, 200 cells, configuration-energy amplitude A = 3.0e4 J/kg.
# NOT energy-consistent: the hot-spot model deposits more heat than the shock delivers (flagged in outputs).
# Units SI.  `hotspots check-config configs/paper.yaml` prints every resolved key.
# This file IS the built-in default (pipeline.config.DEFAULTS reads it): every other study overlays it key by key.
study: paper                  # outputs under results/paper/
preset: paper                 # recorded in every output
model:
  flow: kapila                # F0: instantaneous pressure relaxation (physics.md 1.1, 4.3)
  order: 2                    # MUSCL + SSP-RK2
  limiter: minmod
  cfl: 0.5
  star_state: isentrope       # phase states in the HLLC star regions (physics.md 4.2)
  rest_tolerance: 1.0e-10     # |u| below this fraction of the piston velocity ahead of the wave: at rest, not stepped (physics.md 4.7)
  compaction: {mu_acc: 0.3, tau: null}   # F2 only (flow: finite_rate, docs/finite_rate.md); tau (s) replaces mu_acc
materials:                    # stiffened gas: p = (gamma-1) rho e - gamma p_inf; T = (p+p_inf)/((gamma-1) rho cv)
  solid: {gamma: 5.5, p_inf: 3.1139e9, cv: 1212.1, rho: 1903.0}   # HMX (ECOGEN SG_HMX); cv gives T(1 bar) = 300 K
  gas:   {gamma: 1.4, p_inf: 0.0,      cv: 718.0,  rho: 1.1606}   # air at 1 bar, 300 K
configuration_energy: {A: 3.0e4, m: 1.01, n: 1.4, alpha_s0: 0.5}  # B_s(alpha_s), J/kg (physics.md 3)
grid: {length: 0.016, cells: 200}                                # 1.6 cm bed, dx = 80 um
time: {t_end: 34.0e-6, output_interval: 0.2e-6}                  # saved frames; accumulators are exact per step
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0, rho_s: null, rho_g: null}  # alpha_s: replaced by the random
                              # field below; rho_s, rho_g: null = materials.<phase>.rho
boundary:
  left:  {type: piston, velocity: 60.0}                          # m/s
  right: {type: wall}
hotspot: {conductivity: 0.4538, profile_exponent: 5, pore_radius: 7.0e-6, energy_budget: auto,
          source: configuration, dissipation_fraction: 1.0,   # source: the paper's beta_s Rdot (NOT paid for by
                              # the flow) | dissipation (F2: the solid's relaxation dissipation, docs/energy.md)
          model: closure, shell: {nodes: 16, stretch: 6.0}}   # model: closure (physics.md 5.6) | shell (the pore
                              # shell's heat equation and thermal runaway, docs/hotspot_shell.md; its radial grid)
reaction: {Z: 5.0e19, T_activation: 2.65e4, prefactor: gas_mass_fraction,
           heat: 5.68e6}      # J/kg, released in the pore shell (model shell only; docs/hotspot_shell.md 2.3)
porosity:
  mean: 0.8
  sigma: [0.01, 0.02, 0.03, 0.04, 0.05]   # standard deviation of alpha_s(x, 0); CV_s = sigma/0.8
  field: {type: white_noise}              # one independent draw per cell (paper eq. 5)
  bounds: [0.55, 0.99]                    # truncation by resampling; counts recorded
monte_carlo: {realizations: 600, chunk_size: 150, seed: 20190624, max_failed_fraction: 0.05}  # 4 chunk jobs per sigma
analysis:
  T_ig: [600.0, 650.0, 700.0, 750.0]      # K
  probe: {x: auto, t: 20.2e-6, follow_front: true, front_window: 1.6e-4}   # front_window: m, +-2 cells of the 200-cell grid
  material_frame: false                   # also the residence statistics carried with the solid (physics.md 6.8)
output: {fields: [alpha_s, p, T_ps, rate], dtype: float32, energy_audit: false}   # energy_audit: docs/energy.md
rare_event:                     # subset simulation, `snakemake --cores 2 rare` (pipeline/rare/subset.py, study.py)
  method: subset                # Au & Beck 2001, pCN chains with adaptive scale (Papaioannou et al. 2015)
  performance: T_ps_max         # max over bed cells and steps of T_ps | front_probe (front-following probe at t_h)
  p0: 0.1                       # conditional probability of a level
  n_per_level: 1000             # samples per level; p0 * n_per_level chains of 1/p0 states
  max_levels: 10                # static job grid per sigma; levels after the stopping rule are copies
  seed: null                    # null = monte_carlo.seed (spawn keys distinct from plain Monte Carlo)
  targets:
    T_ig: [600.0, 625.0, 650.0, 675.0, 700.0, 725.0, 750.0, 775.0, 800.0, 825.0, 850.0, 875.0, 900.0,
           925.0, 950.0, 975.0, 1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0, 1900.0,
           2000.0, 2250.0, 2500.0, 2750.0, 3000.0, 3250.0, 3500.0, 3750.0, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0]   # K; the curve's evaluation points
    p_min: 1.0e-7               # levels stop once the next level's probability would be <= p_min
