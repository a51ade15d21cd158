# granulate couple examples/couple-box/couple.yaml --out runs/couple-box
scene: scene.yaml
pbm: pbm.yaml
kernel: all        # dry: every collision coalesces (wet scenes: wet-stokes, the default)
