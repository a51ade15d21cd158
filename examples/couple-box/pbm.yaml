# The PBM of the coupled box: two compartments (the coupling's upper 30 % and the rest) on the coupling's
# classes. The kernels and the exchange come from the DEM windows; the initial distributions are replaced
# by the DEM's bed. A window at every 30 % growth of the mean volume, and at least every 2 s.
grid: {v_min: 2.3695e-8, ratio: 2, classes: 8}   # = the scene's coupling.classes
method: cell_average
compartments:
  - name: zone
    kernel: {type: constant, beta0: 1.0e-4}
    initial: {distribution: monodisperse, number: 100, mean_volume: 3.35e-8}
  - name: bulk
    kernel: {type: constant, beta0: 1.0e-4}
    initial: {distribution: monodisperse, number: 200, mean_volume: 3.35e-8}
exchange:
  - {from: zone, to: bulk, rate: 0.1}
  - {from: bulk, to: zone, rate: 0.1}
triggers: {mean_size_change: 0.3, interval: 2}
end_time: 8
output_interval: 0.5
