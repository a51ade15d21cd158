# Wet binder addition (WBA) in the 1-litre high-shear granulator: the thesis' reference system (tables 2.2
# and 2.4, SPEC §6). 5180 API (MCC) particles of r = 2 mm, 0.2 s of settling, impeller at 443 rpm from
# 0.2 s, a 5.547 wt % HPC solution sprayed at 274.02 g/min from 2 s to 44 s in droplets of r = 1 mm.
# Time step: the thesis' 2.70734e-6 s (= 0.25 x the droplet Rayleigh time; `timestep: auto` gives the same).
# Full length 44 s: about 16 million steps (projected wall time in docs/performance.md); configs/wba-quick.yaml
# exercises every mechanism in minutes.
simulation:
  end_time: 44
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
    start_time: 0.2      # after 0.2 s of settling
nozzles:
  - material: droplet
    position: [0.045, 0.0, 0.075]  # over the moving bed (the ring at r > 35 mm at 443 rpm; SPEC §6, docs/wet.md), below the lid
    direction: [0, 0, -1]
    cone_angle: 30
    spray_radius: 0.004
    speed: 2.0
    mass_rate: 274.02    # g/min (table 2.2)
    start_time: 2.0
    stop_time: 44.0
    concentration: 0.05547
particles:
  insert:
    - material: api
      count: 5180
      region: {cylinder: {center: [0, 0, 0], radius: 0.0615, z_min: 0.027, z_max: 0.0825}}
      max_attempts: 5000
output:
  interval: 0.05
  checkpoint_interval: 0.5
safety:
  max_overlap_ratio: 1.0 # the soft API (G = 1 MPa) squeezed under the blade late in the spray passes 0.5 of a
                         # 1 mm particle's radius (both 44 s runs stopped there at 25.6-25.9 s, 2026-12-21;
                         # docs/performance.md); 1.0 as the coupled benchmark's granules. Not hashed.
