#!/usr/bin/python3
"""Run time against error of the PBM benchmark CSVs (bench/pbm.sh): usage plot_pbm_bench.py CSV PNG.

Draws the 1-D constant-kernel case from CSV and, when CSV-2d.csv exists beside it, the solid x liquid case.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = list(csv.DictReader(open(sys.argv[1])))
csv2 = os.path.splitext(sys.argv[1])[0] + "-2d.csv"
rows2 = list(csv.DictReader(open(csv2))) if os.path.exists(csv2) else []
fig, ax = plt.subplots(1, 3 if rows2 else 2, figsize=(16 if rows2 else 11, 4.5))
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
if rows2:
    for meth, mk in (("CA", "o"), ("FP", "s")):
        for rtol, col in (("0.0001", "C0"), ("1e-06", "C1")):
            sel = [r for r in rows2 if r["method"] == meth and r["rtol"] == rtol]
            ax[2].loglog([max(float(r["err_m20"]), 1e-16) for r in sel], [float(r["wall_s"]) for r in sel], mk + "-", color=col,
                         label=f"{meth} rtol {rtol}")
    ax[2].set_xlabel("M20 relative error (solid x liquid, tau = 10)")
    ax[2].set_ylabel("wall time (s)")
    ax[2].grid(True, which="both", alpha=0.3)
    ax[2].legend(fontsize=7)
fig.suptitle("constant kernel: run time against error (1-D tau = 100, 20-160 classes; 2-D 15x12 to 60x45)")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
print("wrote", sys.argv[2])
