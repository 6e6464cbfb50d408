# physics.md 9.1: Toro test 1 in the pure-phase limit (both phases ideal gas 1.4, alpha_s = 1 - 1e-8).
# Exact: p* = 0.303130, u* = 0.927453, rho*L = 0.426319, rho*R = 0.265574, shock 1.75216 (t = 0.25).
study: verification_toro1
preset: verification
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
materials:
  solid: {gamma: 1.4, p_inf: 0.0, cv: 718.0, rho: 1.0}
  gas:   {gamma: 1.4, p_inf: 0.0, cv: 718.0, rho: 1.0}
configuration_energy: {A: 0.0}
grid: {length: 1.0, cells: 800}
time: {t_end: 0.25, output_interval: 0.25}
initial:
  type: riemann
  x0: 0.5
  left:  {alpha_s: 0.99999999, rho_s: 1.0,   rho_g: 1.0,   u: 0.0, p: 1.0}
  right: {alpha_s: 0.99999999, rho_s: 0.125, rho_g: 0.125, u: 0.0, p: 0.1}
boundary:
  left: {type: transmissive}
  right: {type: transmissive}
porosity: null
analysis: {T_ig: [600.0], probe: {x: auto, t: 0.1, follow_front: false}}
output: {fields: [alpha_s, rho, u, p], dtype: float64}
