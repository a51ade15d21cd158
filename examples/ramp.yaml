# Particles rolling down an inclined triangle mesh (examples/ramp.stl, 14 degrees) onto the floor: how to
# use an STL wall. Paths in the file are relative to this configuration file.
simulation:
  end_time: 0.6
materials:
  - name: bead
    density: 1557
    shear_modulus: 1.0e6
    poisson_ratio: 0.3
    radius_distribution: {kind: uniform, min: 0.0015, max: 0.0025}
walls:
  - name: floor
    plane: {point: [0, 0, 0], normal: [0, 0, 1]}
  - name: ramp
    mesh: {file: ramp.stl}
particles:
  insert:
    - material: bead
      count: 200
      region: {box: {min: [-0.028, 0.0, 0.045], max: [0.028, 0.03, 0.07]}}
output:
  interval: 0.01
