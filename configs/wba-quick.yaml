# QUICK variant of configs/wba.yaml: every mechanism of the wet model within a few minutes on 2 cores.
# What it changes, and why:
#  - end_time 0.5 s instead of 44 s, settling 0.15 s instead of 0.2 s and the impeller from 0.15 s: the bed
#    settles in ~0.1 s of free fall and a short run needs the mixing early;
#  - spray from 0.2 s to 0.5 s at 5 x 274.02 g/min (1370.1 g/min): enough liquid in 0.3 s for absorption,
#    saturation and bounces, bridges, penetration;
#  - outputs every 0.01 s. Everything else (materials, geometry, time step, nozzle) is the reference system.
simulation:
  end_time: 0.5
  timestep: 2.70734e-6   # the droplets' step (0.25 x their Rayleigh time, the thesis' step)
  seed: 2024
  bulk_steps: 8          # multi-rate: every particle but the droplets at 8 x timestep, the viscous dampers
                         # solved together (liquid.viscous_solve auto); bench/multirate.sh accepted it
                         # (docs/performance.md "Multi-rate stepping"). 1 = the reference step everywhere.
  droplet_bulk_step: true  # droplets away from the walls at the bulk step too (their API contacts are stable
                           # there; only steel needs timestep): docs/performance.md "Droplets at the bulk step"
materials:
  - name: api            # microcrystalline cellulose, table 2.4
    kind: api
    density: 1557
    shear_modulus: 1.0e6
    poisson_ratio: 0.3
    radius: 0.002
    porosity: 0.1
    max_liquid_retention: 0.45
    washburn_constant: 3.65e-17
  - name: droplet        # binder solution droplet, table 2.4 (WBA)
    kind: droplet
    density: 1000
    shear_modulus: 1.0e8
    poisson_ratio: 0.25
    radius: 0.001
interactions:
  default:               # table 2.4 (API); every pair, walls included (SPEC §2)
    restitution: 0.575
    sliding_friction: 0.176
    rolling_friction: 0.01
liquid:
  density: 1000
  contact_angle: 1.04877 # rad, table 2.4 (WBA)
  solubility: 0.12
  dissolution_time: 1.0  # s to 95 % of saturation (SPEC §5)
  viscous_capillary_number: 1.0e-3
  high_viscosity: 0.02   # Pa s (SPEC §7)
granulator:
  bowl_radius: 0.062
  bowl_height: 0.083
  lid: true
  impeller:
    tip_radius: 0.05256
    clearance: 0.008
    rpm: 443
    start_time: 0.15     # after 0.15 s of settling
nozzles:
  - material: droplet
    position: [0.045, 0.0, 0.075]  # over the moving bed (the ring at r > 35 mm at 443 rpm; SPEC §6, docs/wet.md), below the lid
    direction: [0, 0, -1]
    cone_angle: 30
    spray_radius: 0.004
    speed: 2.0
    mass_rate: 1370.1    # g/min: 5 x table 2.2
    start_time: 0.2
    stop_time: 0.5
    concentration: 0.05547
particles:
  insert:
    - material: api
      count: 5180
      region: {cylinder: {center: [0, 0, 0], radius: 0.0615, z_min: 0.027, z_max: 0.0825}}
      max_attempts: 5000
output:
  interval: 0.01
  checkpoint_interval: 0.1
coupling:                # DEM statistics for a population balance -> kernels.h5 (docs/coupling.md)
  compartments: {mode: static}                  # the upper 30 % of the bed (SPEC §8); compare: the other two
  classes: {v_min: 1.0e-8, ratio: 2, count: 4}  # the 2 mm MCC sphere (3.35e-8 m^3) is class 1
  window: {start: 0.2, length: 0.1}             # three windows over the spraying
  compare:                                      # measured in the same run -> kernels.h5 /partitions/NAME
    - {name: viscous, mode: dynamic}            # the thesis' viscous compartments (as dba-quick's first)
    - {name: spray, zone: {spray: true}}        # the spray cone's footprint on the upper 30 % of the bed
