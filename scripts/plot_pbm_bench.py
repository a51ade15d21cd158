#!/usr/bin/python3
"""Run time against M2 error of the PBM benchmark CSV (bench/pbm.sh): usage plot_pbm_bench.py CSV PNG."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = list(csv.DictReader(open(sys.argv[1])))
fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
for meth, mk in (("CA", "o"), ("FP", "s")):
    for rtol, col in (("0.0001", "C0"), ("1e-06", "C1"), ("1e-08", "C2")):
        sel = [r for r in rows if r["method"] == meth and r["rtol"] == rtol]
        if not sel:
            continue
        t = [float(r["wall_s"]) for r in sel]
        for a, key in ((ax[0], "err_m2"), (ax[1], "err_density")):
            a.loglog([max(float(r[key]), 1e-16) for r in sel], t, mk + "-", color=col, label=f"{meth} rtol {rtol}")
for a, lab in ((ax[0], "M2 relative error"), (ax[1], "density error (mass-weighted L1)")):
    a.set_xlabel(lab)
    a.set_ylabel("wall time (s)")
    a.grid(True, which="both", alpha=0.3)
ax[0].legend(fontsize=7)
fig.suptitle("constant kernel, tau = 100: run time against error (grid 20-160 classes)")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
print("wrote", sys.argv[2])
