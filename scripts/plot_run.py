#!/usr/bin/python3
"""Plots the time series of a granulate DEM run (run.h5) and a side view of its last snapshot.

usage: /usr/bin/python3 scripts/plot_run.py RUN.h5 [--out DIR]
Writes timeseries.png and snapshot.png (default: beside the file). Needs python3-h5py and
python3-matplotlib (Debian packages, installed by scripts/install-deps.sh).
"""
import argparse
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="run.h5 written by `granulate run`")
    ap.add_argument("--out", help="folder for the PNGs (default: beside the file)")
    a = ap.parse_args()
    out = a.out or os.path.dirname(os.path.abspath(a.run))
    os.makedirs(out, exist_ok=True)
    with h5py.File(a.run, "r") as f:
        ts = {k: f["timeseries"][k][:] for k in f["timeseries"].keys()}
        snaps = sorted(f["snapshots"].keys()) if "snapshots" in f else []
        last = None
        if snaps:
            g = f["snapshots"][snaps[-1]]
            last = {k: g[k][:] for k in ("position", "velocity", "radius", "material")}
            last["time"] = g.attrs["time"]
        names = f.attrs.get("material_names", "")
        names = names.decode() if isinstance(names, bytes) else str(names)
    t = ts["time"]
    fig, ax = plt.subplots(3, 2, figsize=(11, 10), sharex=True)
    ax[0, 0].plot(t, ts["kinetic_energy"], label="translational")
    ax[0, 0].plot(t, ts["rotational_energy"], label="rotational")
    ax[0, 0].set_ylabel("kinetic energy (J)")
    ax[0, 0].legend()
    ax[0, 1].plot(t, ts["mean_speed"], label="mean")
    ax[0, 1].plot(t, ts["max_speed"], label="max")
    ax[0, 1].set_ylabel("speed (m/s)")
    ax[0, 1].legend()
    ax[1, 0].plot(t, ts["pp_contacts"], label="particle-particle")
    ax[1, 0].plot(t, ts["pw_contacts"], label="particle-wall")
    ax[1, 0].set_ylabel("contacts")
    ax[1, 0].legend()
    ax[1, 1].plot(t, ts["max_overlap_ratio"])
    ax[1, 1].set_ylabel("max overlap / radius")
    if "impeller_power" in ts:
        ax[2, 0].plot(t, ts["impeller_torque"])
        ax[2, 0].set_ylabel("impeller torque (N m)")
        ax[2, 1].plot(t, ts["impeller_power"])
        ax[2, 1].set_ylabel("impeller drive power (W)")
    for x in ax[2]:
        x.set_xlabel("time (s)")
    fig.suptitle(os.path.basename(os.path.dirname(os.path.abspath(a.run))))
    fig.tight_layout()
    fig.savefig(os.path.join(out, "timeseries.png"), dpi=110)
    print("wrote", os.path.join(out, "timeseries.png"))
    if last is not None:
        x = last["position"]
        speed = np.linalg.norm(last["velocity"], axis=1)
        fig, ax = plt.subplots(1, 2, figsize=(11, 5))
        sc = ax[0].scatter(x[:, 0], x[:, 2], c=speed, s=4, cmap="viridis")
        ax[0].set_xlabel("x (m)")
        ax[0].set_ylabel("z (m)")
        ax[0].set_aspect("equal")
        ax[0].set_title("side view, coloured by speed (m/s)")
        fig.colorbar(sc, ax=ax[0])
        mats = names.split(",") if names else []
        for m in np.unique(last["material"]):
            sel = last["material"] == m
            ax[1].scatter(x[sel, 0], x[sel, 1], s=4, label=mats[m] if m < len(mats) else str(m))
        ax[1].set_aspect("equal")
        ax[1].set_xlabel("x (m)")
        ax[1].set_ylabel("y (m)")
        ax[1].set_title("top view by material")
        ax[1].legend(markerscale=3)
        fig.suptitle("t = %.3f s" % last["time"])
        fig.tight_layout()
        fig.savefig(os.path.join(out, "snapshot.png"), dpi=110)
        print("wrote", os.path.join(out, "snapshot.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
