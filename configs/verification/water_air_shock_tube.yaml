# physics.md 9.2: water-air shock tube (ECOGEN interfaceWaterAir).  1 m, interface at 0.7 m, t = 240 us.
# Exact: p* = 1.41905e7 Pa, u* = 482.610 m/s, rho*water = 804.445, rho*air = 288.168 kg/m3.
# The "solid" phase slot carries water (gamma 4.4, p_inf 6e8).
study: verification_water_air
preset: verification
model: {flow: kapila, order: 2, limiter: minmod, cfl: 0.5}
materials:
  solid: {gamma: 4.4, p_inf: 6.0e8, cv: 4186.0, rho: 1000.0}   # water
  gas:   {gamma: 1.4, p_inf: 0.0,   cv: 718.0,  rho: 50.0}     # air
configuration_energy: {A: 0.0}
grid: {length: 1.0, cells: 1000}
time: {t_end: 240.0e-6, output_interval: 240.0e-6}
initial:
  type: riemann
  x0: 0.7
  left:  {alpha_s: 0.99999999, rho_s: 1000.0, rho_g: 50.0, u: 0.0, p: 1.0e9}
  right: {alpha_s: 1.0e-8,     rho_s: 1000.0, rho_g: 50.0, u: 0.0, p: 1.0e5}
boundary:
  left: {type: transmissive}
  right: {type: transmissive}
porosity: null
output: {fields: [alpha_s, rho, u, p], dtype: float64}
