# A small wet scene to start from (seconds to run): 60 API and 10 binder particles in a 20 mm cup, sprayed
# from above with a 2 wt % binder solution. Every wet mechanism acts: absorption, bounces off saturated
# APIs, bridges between particles and to the walls, penetration, dissolution. Keys: docs/config.md;
# physics: docs/wet.md. Run: build/app/granulate run examples/wet-cup.yaml --out runs/wet-cup
simulation: {end_time: 0.3, timestep: 2.70734e-6, gravity: [0, 0, -9.81], seed: 3}
materials:
  - {name: api, kind: api, density: 1557, shear_modulus: 1.0e6, poisson_ratio: 0.3, radius: 0.002}
  - {name: binder, kind: binder, density: 1210, shear_modulus: 1.0e6, poisson_ratio: 0.33, radius: 0.002}
  - {name: droplet, kind: droplet, density: 1000, shear_modulus: 1.0e8, poisson_ratio: 0.25, radius: 0.001}
liquid: {}               # table 2.4 / SPEC §5 defaults
walls:
  - {name: floor, plane: {point: [0, 0, 0], normal: [0, 0, 1]}}
  - {name: side, cylinder: {axis_point: [0, 0, 0], axis_direction: [0, 0, 1], radius: 0.02}}
nozzles:
  - {material: droplet, position: [0, 0, 0.03], cone_angle: 40, spray_radius: 0.005, speed: 1.0,
     mass_rate: 300, start_time: 0.0, stop_time: 0.3, concentration: 0.02}
particles:
  insert:
    - {material: api, count: 60, region: {cylinder: {center: [0, 0, 0], radius: 0.019, z_min: 0.0, z_max: 0.02}}}
    - {material: binder, count: 10, region: {cylinder: {center: [0, 0, 0], radius: 0.019, z_min: 0.0, z_max: 0.02}}}
output: {interval: 0.01, checkpoint_interval: 0.05, progress_interval: 0.5}
