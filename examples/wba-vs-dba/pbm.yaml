# The population balance of the WBA / DBA study (examples/wba-vs-dba/README.md): solid x liquid on the
# coupling's classes (centred on the 2 mm model sphere, 3.35e-8 m^3: class 0), two compartments (static:
# 0 the bulk, 1 the upper 30 % of the bed; dynamic: 0 below, 1 at or above 0.02 Pa s). The kernels, the
# exchange and the spray split come from the DEM windows; the constant kernels below are replaced by the
# start window's. Spray: the couple file's `process` (the quick scenes' 0.3 s, then 60 s of wet massing).
# It lands in whole droplets of the scenes' 1 mm (spray_droplet_volume), as the DEM's nozzle sprays them.
grid: {v_min: 2.3695e-8, ratio: 2, classes: 8}          # up to 128 model particles' volume
liquid_grid: {l_min: 1.0e-12, ratio: 2, classes: 22}     # up to 2.1e-6 m^3 per granule (retention of ~90 particles)
compartments:
  - {name: c0, kernel: {type: constant, beta0: 0}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}}
  - {name: c1, kernel: {type: constant, beta0: 0}, initial: {distribution: monodisperse, number: 1, mean_volume: 3.35e-8}}
exchange:
  - {from: c0, to: c1, rate: 0}
  - {from: c1, to: c0, rate: 0}
triggers: {mean_size_change: 0.25, interval: 15}          # a DEM window at 25 % growth of the mean size, at least every 15 s
solver: {rtol: 1.0e-8, atol: 1.0e-12}                   # the balances within 10 rtol (a compartment may run nearly empty)
end_time: 60.3
output_interval: 0.5
spray_droplet_volume: 4.18879e-9   # the scenes' 1 mm droplets: the spray lands in whole droplets (docs/pbm.md "Spray")
