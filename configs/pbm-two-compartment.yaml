# Two-compartment granulation PBM (SPEC §8, static compartments): a viscous spray zone (upper part of the
# bed) with a high coalescence rate, and the bulk, exchanging granules both ways. Numbers are per batch
# (5180 primary particles of r = 2 mm, v = 3.35e-8 m^3, as in the 1-litre DEM scene); kernels in 1/s per pair.
# Run: granulate pbm configs/pbm-two-compartment.yaml
grid: {v_min: 1.0e-11, ratio: 1.4, classes: 50}
method: cell_average
compartments:
  - name: spray_zone
    kernel: {type: constant, beta0: 2.0e-4}
    initial: {distribution: exponential, number: 1550, mean_volume: 3.35e-8}
  - name: bulk
    kernel: {type: constant, beta0: 5.0e-6}
    breakage: {selection_rate: 2.0e5, exponent: 1, daughter: uniform}
    initial: {distribution: exponential, number: 3630, mean_volume: 3.35e-8}
exchange:
  - {from: spray_zone, to: bulk, rate: 0.5}
  - {from: bulk, to: spray_zone, rate: 0.2}
triggers: {mean_size_change: 0.25}
end_time: 120
output_interval: 2
