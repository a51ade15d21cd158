# granulate pbm on the kernel exported from the scene (beta per pair, numbers per compartment), from
# 2000 granules in class 3, with the fixed-pivot method that own_pbm.py implements independently.
grid: {v_min: 4.0e-9, ratio: 1.6, classes: 10}
method: fixed_pivot
compartments:
  - name: bed
    kernel: {type: table, file: ../../runs/kernel-export/beta.h5}
    initial: {distribution: monodisperse, number: 2000, mean_volume: 2.07e-8}
end_time: 0.01
output_interval: 0.0005
solver: {rtol: 1.0e-9}
