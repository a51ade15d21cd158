# Two-compartment wet granulation PBM on the solid x liquid grid: the spray zone receives the 1-litre
# system's 274.02 g/min of liquid (4.567e-6 m^3/s, table 2.2) and exchanges granules with the bulk. Numbers
# are per batch (5180 primary particles of r = 2 mm); kernels in 1/s per pair (constant, placeholders for
# the DEM-derived ones). Run: granulate pbm configs/pbm-wet-two-compartment.yaml
grid: {v_min: 1.0e-11, ratio: 1.5, classes: 30}
liquid_grid: {l_min: 1.0e-10, ratio: 2.0, classes: 12}
compartments:
  - name: spray_zone
    spray_rate: 4.567e-6
    kernel: {type: constant, beta0: 1.0e-4}
    consolidation: {porosity: 0.35, minimum: 0.15, rate: 0.05}
    initial: {distribution: exponential, number: 1550, mean_volume: 3.35e-8}
  - name: bulk
    kernel: {type: constant, beta0: 1.0e-5}
    consolidation: {porosity: 0.35, minimum: 0.15, rate: 0.05}
    initial: {distribution: exponential, number: 3630, mean_volume: 3.35e-8}
exchange:
  - {from: spray_zone, to: bulk, rate: 0.5}
  - {from: bulk, to: spray_zone, rate: 0.2}
triggers: {liquid_content_change: 0.25}
end_time: 42
output_interval: 2
