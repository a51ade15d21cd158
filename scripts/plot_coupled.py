#!/usr/bin/python3
"""Coupled runs side by side (granulate couple, docs/coupling.md "Coupled runs").

usage: /usr/bin/python3 scripts/plot_coupled.py RUN [RUN ...] [--labels A,B,...] --out DIR

RUN is a folder holding couple.h5 (a run still going can be read). Writes DIR/coupled.png:
  d50(t) of the whole bed and per compartment, with the DEM windows on the time axis; the compartment
  populations; the compartments' viscosity as the DEM measured it at each window; the size distribution of
  the whole bed at the start, half-way and at the end (and per compartment at the end); the largest kernel
  entry per compartment over the windows; the exchange rates over the windows.
and DIR/summary.md, a table per run: final d10, d50, d90 of the whole bed, the fraction of fines (solid
volume in the first class: ungranulated model particles), the liquid in pores (the DEM's share of the
granules' liquid inside their pores at the last window), windows (and why they ran), wall time and the DEM's
share of it, status. Needs Debian's python3-numpy, python3-h5py and python3-matplotlib (the system
interpreter, not a virtual environment).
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


def percentile_diameter(pivots, number, p):
    """The diameter below which a fraction p of the solid volume lies (linear in the cumulative volume
    between class pivots; m). The same rule as the PBM's d10/d50/d90 per compartment, for the whole bed."""
    vol = number * pivots
    tot = vol.sum()
    if tot <= 0:
        return 0.0
    cum = np.cumsum(vol) / tot
    d = np.cbrt(6 * pivots / np.pi)
    k = int(np.searchsorted(cum, p))
    if k == 0:
        return d[0]
    if k >= len(d):
        return d[-1]
    f = (p - cum[k - 1]) / max(cum[k] - cum[k - 1], 1e-300)
    return d[k - 1] + f * (d[k] - d[k - 1])


def load(run):
    path = os.path.join(run, "couple.h5")
    if not os.path.exists(path):
        sys.exit(f"plot_coupled: {path}: no couple.h5 (run granulate couple first)")
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # a run still writing it can be read
    with h5py.File(path, "r") as f:
        r = {
            "status": text(f.attrs.get("status", "")),
            "wall": float(f.attrs.get("wall_seconds", np.nan)),
            "dem_wall": float(f.attrs.get("dem_wall_seconds", np.nan)),
            "t": f["times"][()],
            "N": f["number"][()],  # nt x nc x n
            "d50": f["d50"][()],
            "pivots": f["grid/pivots"][()],
            "windows": [],
        }
        ws = f["coupling/windows"]
        for name in sorted(ws):
            g = ws[name]
            w = {
                "t": float(g.attrs["t"]),
                "why": text(g.attrs["why"]),
                "wall": float(g.attrs["wall_seconds"]),
                "kmax": g["kernel"][()].reshape(g["kernel"].shape[0], -1).max(axis=1),
                "exchange": g["exchange"][()],
                "viscosity": g["dem_viscosity"][()] if "dem_viscosity" in g else None,
                "liquid": float(g.attrs.get("bed_liquid", np.nan)),
                "pores": float(g.attrs.get("bed_liquid_in_pores", np.nan)),
            }
            r["windows"].append(w)
    if np.isnan(r["dem_wall"]):
        r["dem_wall"] = sum(w["wall"] for w in r["windows"])
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--labels", default="")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    labels = a.labels.split(",") if a.labels else [os.path.basename(os.path.normpath(r)) for r in a.runs]
    if len(labels) != len(a.runs):
        sys.exit("plot_coupled: as many --labels as runs, please")
    runs = [load(r) for r in a.runs]
    os.makedirs(a.out, exist_ok=True)
    fig, ax = plt.subplots(2, 3, figsize=(17, 9))
    rows = []
    for lab, r, col in zip(labels, runs, plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        nc = r["N"].shape[1]
        piv = r["pivots"]
        d = np.cbrt(6 * piv / np.pi) * 1e3
        total = r["N"].sum(axis=1)  # nt x n
        d50_bed = np.array([percentile_diameter(piv, total[i], 0.5) for i in range(len(r["t"]))])
        ax[0, 0].plot(r["t"], d50_bed * 1e3, "-", lw=2, color=col, label=f"{lab} bed")
        wt = [w["t"] for w in r["windows"]]
        for c in range(nc):
            ls = ":" if c == 0 else "--"
            ax[0, 0].plot(r["t"], r["d50"][:, c] * 1e3, ls, color=col, lw=1, label=f"{lab} c{c}")
            ax[0, 1].plot(r["t"], r["N"][:, c, :].sum(axis=1), ls, color=col, label=f"{lab} c{c}")
            if r["windows"][0]["viscosity"] is not None:
                ax[0, 2].plot(wt, [w["viscosity"][c] for w in r["windows"]], ls, marker="o", color=col, label=f"{lab} c{c}")
            ax[1, 1].semilogy(wt, [w["kmax"][c] if w["kmax"][c] > 0 else np.nan for w in r["windows"]], ls, marker="o", color=col,
                              label=f"{lab} c{c}")
            if nc > 1:
                other = 1 - c if nc == 2 else (c + 1) % nc
                ax[1, 2].semilogy(wt, [w["exchange"][c, other] if w["exchange"][c, other] > 0 else np.nan for w in r["windows"]], ls,
                                  marker="o", color=col, label=f"{lab} c{c}->c{other}")
            vol = r["N"][-1, c, :] * piv
            ax[1, 0].semilogx(d, vol / max(vol.sum(), 1e-300), ls, lw=1, color=col, label=f"{lab} c{c} end")
        for i, alpha in ((0, 0.35), (len(r["t"]) // 2, 0.65), (len(r["t"]) - 1, 1.0)):
            vol = total[i] * piv
            ax[1, 0].semilogx(d, vol / max(vol.sum(), 1e-300), "-", marker=".", alpha=alpha, color=col, label=f"{lab} bed t={r['t'][i]:.3g} s")
        for w in r["windows"]:
            ax[0, 0].axvline(w["t"], color=col, alpha=0.15, lw=0.8)
        end = total[-1]
        fines = (end * piv)[0] / max((end * piv).sum(), 1e-300)
        last = r["windows"][-1]
        pores = last["pores"] / last["liquid"] if last["liquid"] > 0 else float("nan")
        whys = {}
        for w in r["windows"]:
            whys[w["why"]] = whys.get(w["why"], 0) + 1
        share = r["dem_wall"] / r["wall"] if r["wall"] > 0 else float("nan")
        rows.append((lab, percentile_diameter(piv, end, 0.1) * 1e3, percentile_diameter(piv, end, 0.5) * 1e3, percentile_diameter(piv, end, 0.9) * 1e3,
                     percentile_diameter(piv, total[0], 0.5) * 1e3, fines, pores, len(r["windows"]), ", ".join(f"{k} {v}" for k, v in whys.items()),
                     r["wall"], 100 * share, r["status"]))
    ax[0, 0].set(xlabel="process time (s)", ylabel="d50 (mm)", title="d50: bed (thick), compartments (c0 dotted, c1 dashed); lines: windows")
    ax[0, 1].set(xlabel="process time (s)", ylabel="granules", title="compartment population (PBM)")
    ax[0, 2].set(xlabel="process time (s)", ylabel="viscosity (Pa s)", title="compartment viscosity (DEM, each window)")
    ax[1, 0].set(xlabel="equivalent diameter (mm)", ylabel="volume fraction", title="size distribution: bed at start / half-way / end")
    ax[1, 1].set(xlabel="process time (s)", ylabel="largest kernel entry (1/s per pair)", title="kernels over the windows")
    ax[1, 2].set(xlabel="process time (s)", ylabel="exchange (1/s)", title="exchange rates over the windows")
    for x in ax.flat:
        x.legend(fontsize=6)
    fig.tight_layout()
    png = os.path.join(a.out, "coupled.png")
    fig.savefig(png, dpi=100)
    md = os.path.join(a.out, "summary.md")
    with open(md, "w") as f:
        f.write("| run | d10 (mm) | d50 (mm) | d90 (mm) | d50 at the start (mm) | fines (volume in class 0) | liquid in pores | windows | why | "
                "wall time (s) | DEM share | status |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for row in rows:
            f.write("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %d | %s | %.0f | %.0f %% | %s |\n" % row)
    print(f"wrote {png} and {md}")


if __name__ == "__main__":
    main()
