# WBA, static compartments: one of the four runs of examples/wba-vs-dba (README.md).
scene: ../../configs/wba-quick.yaml
pbm: pbm.yaml
kernel: wet-stokes
settle_max: 0.03
process: {spray_start: 0}          # the scene's 0.3 s of spray at its rate, then wet massing to the PBM's end_time
coupling:
  compartments: {mode: static}
  classes: {v_min: 2.3695e-8, ratio: 2, count: 8}
  window: {start: 0.2, length: 0.05}
safety: {max_overlap_ratio: 1.0}   # granules of many particles' volume are single spheres: the impeller squeezes 2 mm spheres against them past 0.5 r (docs/performance.md "Coupling", measurement 3)
