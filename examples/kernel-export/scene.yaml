# A polydisperse MCC bed (lognormal radii 1-3 mm) mixed by the built-in impeller, with the coupling's
# statistics on: kernels.h5 holds, per 0.1 s window and compartment, the collision frequencies and the
# aggregation rate constants beta over 10 solid-volume classes (docs/coupling.md). About a minute here.
# Commands: examples/kernel-export/README.md
simulation:
  end_time: 0.5
  timestep: 1.0e-5
  seed: 7
materials:
  - name: api
    density: 1557
    shear_modulus: 1.0e6
    poisson_ratio: 0.3
    radius: 0.002
    radius_distribution: {kind: lognormal, min: 0.001, max: 0.003, median: 0.0017, sigma: 0.35}
interactions:
  default: {restitution: 0.575, sliding_friction: 0.176, rolling_friction: 0.01}
granulator:
  bowl_radius: 0.062
  bowl_height: 0.083
  lid: true
  impeller: {tip_radius: 0.05256, clearance: 0.008, rpm: 443, start_time: 0.1}
particles:
  insert:
    - material: api
      count: 2500
      region: {cylinder: {center: [0, 0, 0], radius: 0.0615, z_min: 0.02, z_max: 0.0825}}
      max_attempts: 5000
output:
  interval: 0.05
  snapshot_interval: 0.25
coupling:
  classes: {v_min: 4.0e-9, ratio: 1.6, count: 10}   # a 1 mm sphere is 4.19e-9 m^3, a 3 mm one 1.13e-7
  window: {start: 0.2, length: 0.1}
