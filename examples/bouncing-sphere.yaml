# One glass sphere dropped on a steel floor: the smallest scene, and the textbook check of the contact law
# (its rebound height ratio is e^2 = 0.81 per bounce). Run: granulate run examples/bouncing-sphere.yaml
simulation:
  end_time: 0.5
  timestep: auto
materials:
  - name: glass
    density: 2500
    shear_modulus: 2.0e10
    poisson_ratio: 0.22
    radius: 0.001
interactions:
  default: {restitution: 0.9, sliding_friction: 0.3, rolling_friction: 0.0}
walls:
  - name: floor
    plane: {point: [0, 0, 0], normal: [0, 0, 1]}
particles:
  explicit:
    - material: glass
      position: [0, 0, 0.02]
output:
  interval: 0.005
