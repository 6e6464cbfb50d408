# physics.md 9.4: epoxy-spinel mixture (ECOGEN SG_epoxy / SG_spinel), alpha_epoxy = 0.5954, piston 1000 m/s.
# Phase-Hugoniot jump: sigma = 4636.4 m/s, p1 = 10.07 GPa; c_W0 = 3097.7 m/s.  The "solid" slot is spinel.
study: verification_epoxy_spinel
preset: verification
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
materials:
  solid: {gamma: 1.62, p_inf: 141.0e9, cv: 1000.0, rho: 3622.0}   # spinel
  gas:   {gamma: 2.43, p_inf: 5.3e9,   cv: 1000.0, rho: 1185.0}   # epoxy
configuration_energy: {A: 0.0}
grid: {length: 0.1, cells: 200}
time: {t_end: 12.0e-6, output_interval: 0.5e-6}
initial: {type: uniform, alpha_s: 0.4046, p: 1.0e5, u: 0.0}
boundary:
  left: {type: piston, velocity: 1000.0}
  right: {type: wall}
porosity: null
analysis: {T_ig: [600.0], probe: {x: auto, t: 6.0e-6, follow_front: false}}
output: {fields: [alpha_s, rho, u, p], dtype: float64}
