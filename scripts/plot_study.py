#!/usr/bin/python3
"""Figure set of a wet granulation study (the data behind thesis figures 3.1-3.14, SPEC §7).

usage: plot_study.py RUN.h5 [RUN2.h5] [--labels WBA,DBA] [--out DIR]

One run: one column of plots; two runs (e.g. WBA and DBA): side by side with shared axes. Writes PNGs into
DIR (default: the first run's folder): fractions.png, viscosity.png, profiles.png, liquid.png, binder.png,
speed.png, velocity_field.png, capillary.png, bridge_force.png, collisions.png, bridges.png, balance.png,
snapshot.png (particles coloured by viscosity, like figure 3.1). The datasets are defined in docs/output.md.
"""
import argparse
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    f = h5py.File(path, "r")
    ts = f["timeseries"]
    if "fraction_high_viscosity" not in ts:
        sys.exit(f"{path}: not a wet run (no wet diagnostics in /timeseries)")
    return f, ts


def series_plot(runs, labels, out, name, title, keys, ylabel, logy=False):
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4), sharey=True, squeeze=False)
    for ax, (f, ts), lab in zip(axes[0], runs, labels):
        t = ts["time"][:]
        for key, legend in keys:
            y = ts[key][:]
            (ax.semilogy if logy else ax.plot)(t, np.where(y > 0, y, np.nan) if logy else y, label=legend)
        ax.set_title(f"{lab}: {title}")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel(ylabel)
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)
    return name


def profiles_plot(runs, labels, out):
    fig, axes = plt.subplots(2, len(runs), figsize=(5.5 * len(runs), 7), squeeze=False)
    for col, ((f, ts), lab) in enumerate(zip(runs, labels)):
        nb = int(ts.attrs["profile_bins"])
        H, R = float(ts.attrs["profile_height"]), float(ts.attrs["profile_radius"])
        t = ts["time"][:]
        picks = sorted(set(np.linspace(0, len(t) - 1, 4).astype(int)))
        for row, (key, ext, xl) in enumerate((("viscosity_vs_height", H, "height (m)"), ("viscosity_vs_radius", R, "distance to the axis (m)"))):
            ax = axes[row][col]
            centres = (np.arange(nb) + 0.5) * ext / nb
            for k in picks:
                ax.plot(centres, ts[key][k], "o-", label=f"t = {t[k]:.2f} s")
            ax.set_xlabel(xl)
            ax.set_ylabel("mean viscosity of wet API (Pa s)")
            ax.set_title(f"{lab}: viscosity profile")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "profiles.png"), dpi=110)
    plt.close(fig)
    return "profiles.png"


def velocity_plot(runs, labels, out):
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4.5), squeeze=False)
    for ax, (f, ts), lab in zip(axes[0], runs, labels):
        nb = int(ts.attrs["profile_bins"])
        H, R = float(ts.attrs["profile_height"]), float(ts.attrs["profile_radius"])
        v = ts["velocity_field"][-1]  # (radius bin, height bin, 3)
        r = (np.arange(nb) + 0.5) * R / nb
        z = (np.arange(nb) + 0.5) * H / nb
        rr, zz = np.meshgrid(r, z, indexing="ij")
        c = ax.pcolormesh(np.linspace(0, R, nb + 1), np.linspace(0, H, nb + 1), v[:, :, 1].T, shading="flat", cmap="viridis")
        ax.quiver(rr, zz, v[:, :, 0], v[:, :, 2], color="w")
        fig.colorbar(c, ax=ax, label="tangential velocity (m/s)")
        ax.set_xlabel("distance to the axis (m)")
        ax.set_ylabel("height (m)")
        ax.set_title(f"{lab}: API velocity field, t = {ts['time'][-1]:.2f} s")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "velocity_field.png"), dpi=110)
    plt.close(fig)
    return "velocity_field.png"


def snapshot_plot(runs, labels, out):
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4.5), squeeze=False)
    for ax, (f, ts), lab in zip(axes[0], runs, labels):
        snaps = sorted(f["snapshots"].keys())
        if not snaps:
            ax.set_title(f"{lab}: no snapshots")
            continue
        g = f["snapshots"][snaps[-1]]
        x = g["position"][:]
        kind = g["kind"][:] if "kind" in g else np.zeros(len(x), int)
        mu = g["viscosity"][:] if "viscosity" in g else np.zeros(len(x))
        api = kind == 1
        sel = api & (np.abs(x[:, 1]) < 0.01)  # a 20 mm slab through the axis
        sc = ax.scatter(x[sel, 0], x[sel, 2], c=np.where(mu[sel] > 0, mu[sel], np.nan), s=12, cmap="plasma",
                        norm=matplotlib.colors.LogNorm(vmin=1e-3, vmax=0.6))
        dry = sel & (mu <= 0)
        ax.scatter(x[dry, 0], x[dry, 2], s=12, facecolors="none", edgecolors="0.6", label="dry API")
        others = (kind != 1) & (np.abs(x[:, 1]) < 0.01)
        ax.scatter(x[others, 0], x[others, 2], s=6, c="tab:blue", label="binder / droplets")
        fig.colorbar(sc, ax=ax, label="viscosity of external liquid (Pa s)")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_title(f"{lab}: t = {g.attrs['time']:.2f} s, slab |y| < 10 mm")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "snapshot.png"), dpi=110)
    plt.close(fig)
    return "snapshot.png"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--labels", default=None)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    if len(a.runs) > 2:
        sys.exit("give one or two run files")
    labels = a.labels.split(",") if a.labels else [os.path.basename(os.path.dirname(os.path.abspath(p))) for p in a.runs]
    out = a.out or os.path.dirname(os.path.abspath(a.runs[0]))
    os.makedirs(out, exist_ok=True)
    runs = [load(p) for p in a.runs]
    made = [
        series_plot(runs, labels, out, "fractions.png", "API viscosity classes", [("fraction_high_viscosity", "high"), ("fraction_low_viscosity", "low"), ("fraction_dry", "dry")], "fraction of API"),
        series_plot(runs, labels, out, "viscosity.png", "mean viscosity", [("viscosity_high", "high class"), ("viscosity_low", "low class"), ("viscosity_mean", "all wet API")], "Pa s", logy=True),
        profiles_plot(runs, labels, out),
        series_plot(runs, labels, out, "liquid.png", "liquid / liquid sprayed", [("liquid_external_fraction", "external"), ("liquid_internal_fraction", "internal"), ("liquid_droplets_fraction", "droplets"), ("liquid_bridges_fraction", "bridges")], "fraction"),
        series_plot(runs, labels, out, "binder.png", "undissolved binder", [("undissolved_binder_fraction", "powder / initial powder")], "fraction"),
        series_plot(runs, labels, out, "speed.png", "mean speed per class", [("speed_high", "high"), ("speed_low", "low"), ("speed_dry", "dry")], "m/s"),
        velocity_plot(runs, labels, out),
        series_plot(runs, labels, out, "capillary.png", "capillary number of the bridges", [("capillary_number_mean", "mean"), ("capillary_number_max", "max")], "Ca", logy=True),
        series_plot(runs, labels, out, "bridge_force.png", "bridge force per API", [("bridge_force_per_api", "mean |F| per API")], "N"),
        series_plot(runs, labels, out, "collisions.png", "API-API collisions per class", [("collision_frequency_high", "high"), ("collision_frequency_low", "low"), ("collision_frequency_dry", "dry")], "new contacts per second"),
        series_plot(runs, labels, out, "bridges.png", "bridges per API", [("bridges_per_api", "mean")], "bridges"),
        series_plot(runs, labels, out, "balance.png", "mass balance closure", [("water_balance_error", "water"), ("binder_balance_error", "binder")], "relative error"),
        snapshot_plot(runs, labels, out),
    ]
    for m in made:
        print("wrote", os.path.join(out, m))


if __name__ == "__main__":
    main()
