#!/usr/bin/python3
"""Coupled runs side by side (granulate couple, docs/coupling.md "Coupled runs").

usage: /usr/bin/python3 scripts/plot_coupled.py RUN [RUN ...] [--labels A,B,...] --out DIR

RUN is a folder holding couple.h5. Writes DIR/coupled.png (d50(t) per compartment with the windows on the
time axis, the compartment populations, the size distribution at the end per compartment, the kernel's
largest entry per compartment over the windows) and DIR/summary.md (a table: final d10/d50/d90, fraction of
fines, windows, their reasons, DEM wall-time share). Needs Debian's python3-numpy, python3-h5py and
python3-matplotlib (the system interpreter, not a virtual environment).
"""
import argparse
import os
import sys

import h5py
import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def load(run):
    path = os.path.join(run, "couple.h5")
    if not os.path.exists(path):
        sys.exit(f"plot_coupled: {path}: no couple.h5 (run granulate couple first)")
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # a run still writing it can be read
    with h5py.File(path, "r") as f:
        r = {
            "status": text(f.attrs.get("status", "")),
            "t": f["times"][()],
            "N": f["number"][()],  # nt x nc x n
            "d10": f["d10"][()],
            "d50": f["d50"][()],
            "d90": f["d90"][()],
            "pivots": f["grid/pivots"][()],
            "windows": [],
        }
        ws = f["coupling/windows"]
        for name in sorted(ws):
            g = ws[name]
            r["windows"].append(
                {
                    "t": float(g.attrs["t"]),
                    "why": text(g.attrs["why"]),
                    "wall": float(g.attrs["wall_seconds"]),
                    "kmax": g["kernel"][()].reshape(g["kernel"].shape[0], -1).max(axis=1),
                }
            )
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--labels", default="")
    ap.add_argument("--out", required=True)
    ap.add_argument("--fines", type=float, default=0.0, help="fines: granules with d below this (m); default: the first class")
    a = ap.parse_args()
    labels = a.labels.split(",") if a.labels else [os.path.basename(os.path.normpath(r)) for r in a.runs]
    if len(labels) != len(a.runs):
        sys.exit("plot_coupled: as many --labels as runs, please")
    runs = [load(r) for r in a.runs]
    os.makedirs(a.out, exist_ok=True)
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    rows = []
    for lab, r, col in zip(labels, runs, plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        nc = r["N"].shape[1]
        for c in range(nc):
            ls = "-" if c == 0 else "--"
            ax[0, 0].plot(r["t"], r["d50"][:, c] * 1e3, ls, color=col, label=f"{lab} c{c}")
            ax[0, 1].plot(r["t"], r["N"][:, c, :].sum(axis=1), ls, color=col, label=f"{lab} c{c}")
            d = np.cbrt(6 * r["pivots"] / np.pi) * 1e3
            vol = r["N"][-1, c, :] * r["pivots"]
            ax[1, 0].semilogx(d, vol / max(vol.sum(), 1e-300), ls, marker=".", color=col, label=f"{lab} c{c}")
            ax[1, 1].semilogy([w["t"] for w in r["windows"]], [w["kmax"][c] if w["kmax"][c] > 0 else np.nan for w in r["windows"]], ls, marker="o", color=col,
                              label=f"{lab} c{c}")
        for w in r["windows"]:
            ax[0, 0].axvline(w["t"], color=col, alpha=0.15, lw=0.8)
        total = r["N"][-1].sum(axis=0)
        d = np.cbrt(6 * r["pivots"] / np.pi)
        fine_cut = a.fines if a.fines > 0 else d[0] * 1.0000001
        fines = (total * r["pivots"])[d <= fine_cut].sum() / max((total * r["pivots"]).sum(), 1e-300)
        whys = {}
        for w in r["windows"]:
            whys[w["why"]] = whys.get(w["why"], 0) + 1
        dem_wall = sum(w["wall"] for w in r["windows"])
        rows.append((lab, r["d10"][-1].max() * 1e3, r["d50"][-1].max() * 1e3, r["d90"][-1].max() * 1e3, fines, len(r["windows"]),
                     ", ".join(f"{k} {v}" for k, v in whys.items()), dem_wall, r["status"]))
    ax[0, 0].set(xlabel="process time (s)", ylabel="d50 (mm)", title="d50 per compartment (lines: DEM windows)")
    ax[0, 1].set(xlabel="process time (s)", ylabel="granules", title="compartment population")
    ax[1, 0].set(xlabel="equivalent diameter (mm)", ylabel="volume fraction", title="size distribution at the end")
    ax[1, 1].set(xlabel="process time (s)", ylabel="largest kernel entry (1/s per pair)", title="kernels over the windows")
    for x in ax.flat:
        x.legend(fontsize=7)
    fig.tight_layout()
    png = os.path.join(a.out, "coupled.png")
    fig.savefig(png, dpi=110)
    md = os.path.join(a.out, "summary.md")
    with open(md, "w") as f:
        f.write("| run | d10 (mm, largest of the compartments) | d50 (mm) | d90 (mm) | fines (volume) | windows | why | DEM wall time (s) | status |\n")
        f.write("|---|---|---|---|---|---|---|---|---|\n")
        for row in rows:
            f.write("| %s | %.3f | %.3f | %.3f | %.3f | %d | %s | %.1f | %s |\n" % row)
    print(f"wrote {png} and {md}")


if __name__ == "__main__":
    main()
