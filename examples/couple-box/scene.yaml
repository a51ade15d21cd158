# The smallest coupled run (granulate couple, docs/coupling.md "Coupled runs"): 300 spheres of 2 mm poured
# into a 50 mm box; the coupling's 8 classes are the PBM's grid. Dry, so couple.yaml takes every collision
# as coalescing (kernel: all): a test of the loop's mechanics, not a granulation model. About a second.
simulation:
  end_time: 10
  timestep: 2.0e-5
  seed: 5
materials:
  - name: grain
    shear_modulus: 1.0e6
    radius: 0.002
walls:
  - plane: {point: [0, 0, 0], normal: [0, 0, 1]}
  - plane: {point: [0, 0, 0], normal: [1, 0, 0]}
  - plane: {point: [0.05, 0, 0], normal: [-1, 0, 0]}
  - plane: {point: [0, 0, 0], normal: [0, 1, 0]}
  - plane: {point: [0, 0.05, 0], normal: [0, -1, 0]}
particles:
  insert:
    - material: grain
      count: 300
      region: {box: {min: [0, 0, 0.0], max: [0.05, 0.05, 0.08]}}
coupling:
  classes: {v_min: 2.3695e-8, ratio: 2, count: 8}   # class 0 pivot (v_min sqrt 2) = the 2 mm sphere, 3.351e-8 m^3
  window: {start: 0, length: 0.04, batches: 4}
