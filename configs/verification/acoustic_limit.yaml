# physics.md 9.6: acoustic limit.  A 0.01 m/s piston in PHYS HMX-air gives sigma = 21.47 m/s ~ c_W = 21.44 m/s,
# the Wood speed (not the frozen 3000 m/s): relaxation must recover the Kapila K term.
study: verification_acoustic
preset: physical
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
configuration_energy: {A: 2000.0}
grid: {length: 0.004, cells: 200}
time: {t_end: 120.0e-6, output_interval: 5.0e-6}
initial: {type: uniform, alpha_s: 0.8, p: 1.0e5, u: 0.0}
boundary:
  left: {type: piston, velocity: 0.01}
  right: {type: wall}
porosity: null
analysis: {T_ig: [600.0], probe: {x: auto, t: 60.0e-6, follow_front: false}}
output: {fields: [alpha_s, u, p], dtype: float64}
