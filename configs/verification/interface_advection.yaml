# physics.md 9.3: water-air interface advected at 1000 m/s (ECOGEN transports/interfaceWaterAir).
# Pass: p and u uniform to round-off (tolerance scaled by p_inf/p, physics.md 11); interface at 0.8 m.
study: verification_advection
preset: verification
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
materials:
  solid: {gamma: 4.4, p_inf: 6.0e8, cv: 4186.0, rho: 1000.0}   # water
  gas:   {gamma: 1.4, p_inf: 0.0,   cv: 718.0,  rho: 1.0}      # air
configuration_energy: {A: 0.0}
grid: {length: 1.0, cells: 800}
time: {t_end: 500.0e-6, output_interval: 500.0e-6}
initial:
  type: riemann
  x0: 0.3
  left:  {alpha_s: 0.999999, rho_s: 1000.0, rho_g: 1.0, u: 1000.0, p: 1.0e5}
  right: {alpha_s: 1.0e-6,   rho_s: 1000.0, rho_g: 1.0, u: 1000.0, p: 1.0e5}
boundary:
  left: {type: transmissive}
  right: {type: transmissive}
porosity: null
analysis: {T_ig: [600.0], probe: {x: auto, t: 1.0e-4, follow_front: false}}
output: {fields: [alpha_s, rho, u, p], dtype: float64}
