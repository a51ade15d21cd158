# Dry mixing in the 1-litre high-shear granulator (SPEC §6, tables 2.2 and 2.4): 5180 API (MCC) and
# 278 binder (HPC) particles of r = 2 mm, random fill, 0.2 s settling, then the impeller at 443 rpm.
# No liquid yet. The default length (0.5 s: settling plus 0.3 s of mixing) finishes in a few minutes on
# 2 cores; set simulation.end_time to the study length (e.g. 44) for the full run.
simulation:
  end_time: 0.5          # s  (full study: 44)
  timestep: 1.0e-5       # s  (0.037 x the API Rayleigh time; the dry benchmark step)
  seed: 2024
materials:
  - name: api            # microcrystalline cellulose, table 2.4
    density: 1557
    shear_modulus: 1.0e6
    poisson_ratio: 0.3
    radius: 0.002
  - name: binder         # HPC EXF powder, table 2.4
    density: 1210
    shear_modulus: 1.0e6
    poisson_ratio: 0.33
    radius: 0.002
interactions:
  default:               # table 2.4 (API); used for every pair, walls included (SPEC §2)
    restitution: 0.575
    sliding_friction: 0.176
    rolling_friction: 0.01
granulator:
  bowl_radius: 0.062
  bowl_height: 0.083
  lid: true
  impeller:
    tip_radius: 0.05256
    clearance: 0.008
    rpm: 443
    start_time: 0.2      # after 0.2 s of settling
particles:
  insert:
    - material: api
      count: 5180
      region: {cylinder: {center: [0, 0, 0], radius: 0.0615, z_min: 0.027, z_max: 0.0825}}
      max_attempts: 5000
    - material: binder
      count: 278
      region: {cylinder: {center: [0, 0, 0], radius: 0.0615, z_min: 0.027, z_max: 0.0825}}
      max_attempts: 5000
output:
  interval: 0.01
  checkpoint_interval: 0.1
