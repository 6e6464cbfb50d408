# physics.md 9.5: compaction wave in HMX-air (PHYS materials), uniform alpha_s = 0.8, piston 60 m/s, 34 us.
# Phase-Hugoniot jump: sigma = 358.01 m/s, P1 = 32.807 MPa; the relaxation route converges to ~341.8 m/s.
study: verification_hmx_air
preset: physical
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
configuration_energy: {A: 2000.0}      # the energy-consistent amplitude (physical preset)
grid: {length: 0.016, cells: 200}
time: {t_end: 34.0e-6, output_interval: 1.0e-6}
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}
boundary:
  left: {type: piston, velocity: 60.0}
  right: {type: wall}
porosity: null                         # deterministic run
output: {fields: [alpha_s, rho, u, p, T_s, T_ps, rate, E_hs], dtype: float64}
