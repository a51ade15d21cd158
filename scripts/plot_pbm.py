#!/usr/bin/python3
"""PSD evolution of a `granulate pbm` run: usage plot_pbm.py PBM.h5 [--out DIR].

Writes psd.png (volume density per compartment at several times, and the total) and d50.png (d10/d50/d90
against time per compartment). Needs python3-h5py and python3-matplotlib (Debian packages).
"""
import argparse
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("run")
ap.add_argument("--out")
a = ap.parse_args()
out = a.out or os.path.dirname(os.path.abspath(a.run))
with h5py.File(a.run, "r") as f:
    t = f["times"][:]
    N = f["number"][:]  # nt x nc x n
    edges = f["grid/edges"][:]
    piv = f["grid/pivots"][:]
    names = f.attrs["compartment_names"]
    names = (names.decode() if isinstance(names, bytes) else str(names)).split(",")
    d10, d50, d90 = f["d10"][:], f["d50"][:], f["d90"][:]
diam = np.cbrt(6 * piv / np.pi) * 1e3  # mm
dlog = np.diff(np.log(np.cbrt(6 * edges / np.pi)))
nt, nc, n = N.shape
picks = sorted(set(np.linspace(0, nt - 1, 5).astype(int)))
fig, ax = plt.subplots(1, nc + 1, figsize=(4.5 * (nc + 1), 4), sharey=True)
for c in range(nc + 1):
    for k in picks:
        vol = (N[k].sum(axis=0) if c == nc else N[k, c]) * piv
        tot = (N[k] * piv).sum()
        ax[c].semilogx(diam, vol / tot / dlog, label="t = %.0f s" % t[k])
    ax[c].set_title("total" if c == nc else names[c])
    ax[c].set_xlabel("diameter (mm)")
ax[0].set_ylabel("volume density q3(ln d) (share of the batch)")
ax[0].legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(out, "psd.png"), dpi=110)
fig, ax = plt.subplots(figsize=(6, 4))
for c in range(nc):
    ax.plot(t, d50[:, c] * 1e3, label=names[c] + " d50")
    ax.fill_between(t, d10[:, c] * 1e3, d90[:, c] * 1e3, alpha=0.2)
ax.set_xlabel("time (s)")
ax.set_ylabel("diameter (mm); band d10-d90")
ax.legend()
fig.tight_layout()
fig.savefig(os.path.join(out, "d50.png"), dpi=110)
print("wrote", os.path.join(out, "psd.png"), "and", os.path.join(out, "d50.png"))
