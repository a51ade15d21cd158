#!/usr/bin/python3
"""The report of bench/coupling.sh: accuracy against cost of the coupling schemes.

usage: /usr/bin/python3 bench/coupling_report.py OUT RUN [RUN ...]

RUN names folders OUT/RUN holding couple.h5; the ones called reference-s* are the reference (a window at
every output interval of process time) with different DEM seeds; replay-sK is the first complete reference replayed
without the DEM on its recorded kernels (it must equal that reference), and noise-* are replays with the
kernels' statistical noise (`granulate couple --replay --kernel-noise`): the standard deviation of their
final d50, relative to the growth, is the kernels' error bar. For every run: wall time, DEM share, windows, and the
error of the final whole-bed d50 and d90 and of the size distribution (L1 of the volume fractions per class)
against the reference's mean. d50's error is relative to the reference's growth, d50_ref(T) - d50(0), and is
shown beside the reference's own spread over its seeds (the standard deviation of its final d50, relative to
the same growth). Writes OUT/coupling.csv and OUT/coupling.png; prints a table and, last, the line
    coupling triggered: d50 error E at W s (reference R s)
for the triggered run whose error is smallest among those at <= 1/5 of the reference's wall time (or the
cheapest triggered run when none is), E in % of the growth, W and R wall seconds (R: the mean over seeds).
Runs that started from a shared DEM start (OUT/start-s*, `granulate couple --start-only`) have its cost in
none of their wall times; it is printed apart, with the reference's wall time including it.
The line before it says whether the issue's target holds: |E| within 2 % of the growth, or within the
reference's seed spread where that is larger ("not below the seed spread"), at W <= R / 5, on a reference
whose d50 at least doubled.
A reference that lost more than 1 % of its solid volume beyond the grid's last class cannot judge the
schemes (E: n/a, said why). A reference whose d50 did not grow (more than half the volume still single
particles) has no relative d50 error (E: n/a); the mean volume's error relative to its growth is then the measure of the table, the plot
and the choice.
"""
import os
import re
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
from plot_coupled import percentile_diameter  # noqa: E402


def load(path):
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    with h5py.File(os.path.join(path, "couple.h5"), "r") as f:
        piv = f["grid/pivots"][()]
        N = f["number"][()].sum(axis=1)  # nt x n, the whole bed
        status = f.attrs["status"]
        status = status.decode() if isinstance(status, bytes) else str(status)
        return {
            "status": status,
            "wall": float(f.attrs.get("wall_seconds", np.nan)),
            "dem": float(f.attrs.get("dem_wall_seconds", np.nan)),
            "windows": int(f.attrs.get("windows", len(f["coupling/windows"]))),
            "d50_0": percentile_diameter(piv, N[0], 0.5),
            "d50": percentile_diameter(piv, N[-1], 0.5),
            "d90": percentile_diameter(piv, N[-1], 0.9),
            "psd": N[-1] * piv / max((N[-1] * piv).sum(), 1e-300),
            "mean_0": (N[0] * piv).sum() / max(N[0].sum(), 1e-300),
            "mean": (N[-1] * piv).sum() / max(N[-1].sum(), 1e-300),
            "t_end": float(f["times"][-1]),
            # The share of the solid volume that left the grid beyond its last class (lost_volume over the
            # initial solid volume): the d50 of what stays is then not the bed's.
            "lost": float(f["mass_balance/lost_volume"][-1] / max(f["mass_balance/solid_volume"][0], 1e-300)),
        }


def shared_starts(out):
    """The wall seconds of each shared DEM start OUT/start-s* (`granulate couple --start-only`), from its log."""
    found = {}
    for d in sorted(os.listdir(out)):
        log = os.path.join(out, d, "couple.log")
        if d.startswith("start-") and os.path.isfile(log):
            m = re.search(r"DEM start written: .*, ([0-9.]+) s of wall time\)", open(log).read())
            if m:
                found[d] = float(m.group(1))
    return found


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, names = sys.argv[1], sys.argv[2:]
    runs = {}
    for n in names:
        p = os.path.join(out, n)
        if not os.path.exists(os.path.join(p, "couple.h5")):
            print(f"coupling_report: {n}: no couple.h5 (failed? see {p}.out)", file=sys.stderr)
            continue
        runs[n] = load(p)
    # The replay of the first complete reference, replay-sK of reference-sK.
    replay_name = next((n for n in runs if n.startswith("replay-s")), None)
    replay = runs.pop(replay_name) if replay_name else None
    replayed = "reference-" + replay_name[len("replay-"):] if replay_name else None
    noisy = [runs.pop(n) for n in list(runs) if n.startswith("noise-")]
    refs = [r for n, r in runs.items() if n.startswith("reference") and r["status"] == "complete"]
    if not refs:
        sys.exit("coupling_report: no complete reference run")
    lost_ref = max(r["lost"] for r in refs)
    d50_ref = np.mean([r["d50"] for r in refs])
    d90_ref = np.mean([r["d90"] for r in refs])
    psd_ref = np.mean([r["psd"] for r in refs], axis=0)
    growth = d50_ref - np.mean([r["d50_0"] for r in refs])
    if growth < 1e-9:  # no d50 growth (more than half the volume still in the first class): no relative error
        growth = 0.0
    mean_ref = np.mean([r["mean"] for r in refs])
    mean_growth = mean_ref - np.mean([r["mean_0"] for r in refs])

    spread = np.std([r["d50"] for r in refs], ddof=1) / growth if len(refs) > 1 and growth > 0 else float("nan")
    if not np.isfinite(spread) and len(refs) > 1 and mean_growth > 0:  # d50 did not grow: the mean volume's spread
        spread = np.std([r["mean"] for r in refs], ddof=1) / mean_growth
    wall_ref = np.mean([r["wall"] for r in refs])
    # The kernels' statistical error bar on d50 (replays of the first reference with noisy kernels).
    kerr = float("nan")
    noisy = [r for r in noisy if r["status"] == "complete"]
    if len(noisy) > 1 and growth > 0:
        kerr = np.std([r["d50"] for r in noisy], ddof=1) / growth
    rows = []
    for n, r in runs.items():
        e50 = (r["d50"] - d50_ref) / growth if growth > 0 else float("nan")
        em = (r["mean"] - mean_ref) / mean_growth if mean_growth > 0 else float("nan")
        rows.append((n, r["status"], r["wall"], r["dem"] / r["wall"] if r["wall"] > 0 else float("nan"), r["windows"], r["d50"] * 1e3,
                     r["d90"] * 1e3, e50, (r["d90"] - d90_ref) / d90_ref, np.abs(r["psd"] - psd_ref).sum(), em))
    with open(os.path.join(out, "coupling.csv"), "w") as f:
        f.write("run,status,wall_s,dem_share,windows,d50_mm,d90_mm,d50_error_of_growth,d90_error,psd_l1,mean_volume_error_of_growth,"
                "reference_seed_spread_of_growth\n")
        for row in rows:
            f.write("%s,%s,%.1f,%.3f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n" % (row + (spread,)))
    print(f"reference: {len(refs)} seeds, d50 {np.mean([r['d50_0'] for r in refs]) * 1e3:.3f} -> {d50_ref * 1e3:.3f} mm "
          f"(growth {growth * 1e3:.3f} mm, x{d50_ref / max(np.mean([r['d50_0'] for r in refs]), 1e-300):.2f}), seed spread {100 * spread:.1f} % of "
          f"the growth, wall {wall_ref:.0f} s")
    starts = shared_starts(out)
    if starts:
        print("shared DEM starts (the approach to coupling.window.start, once per seed, in no run's wall time): " +
              ", ".join(f"{k} {w:.1f} s" for k, w in starts.items()) +
              f"; the reference with its start: {wall_ref + np.mean(list(starts.values())):.0f} s")
    print(f"reference mean volume {np.mean([r['mean_0'] for r in refs]):.4g} -> {mean_ref:.4g} m^3 (x{mean_ref / max(np.mean([r['mean_0'] for r in refs]), 1e-300):.3f})")
    if replay is not None and replayed in runs:
        r1 = runs[replayed]
        print(f"replay of {replayed} without the DEM ({replay['wall']:.1f} s): d50 {replay['d50'] * 1e3:.4f} mm against "
              f"{r1['d50'] * 1e3:.4f} mm, PSD L1 {np.abs(replay['psd'] - r1['psd']).sum():.2e}")
    if noisy:
        print(f"kernels' statistical error bar: {len(noisy)} replays of {replayed} with noisy kernels, final d50 "
              f"{np.mean([r['d50'] for r in noisy]) * 1e3:.3f} +- {np.std([r['d50'] for r in noisy], ddof=1) * 1e3 if len(noisy) > 1 else float('nan'):.3f} mm"
              f" ({100 * kerr:.1f} % of the growth)")
    print("| run | status | wall (s) | DEM share | windows | d50 (mm) | d90 (mm) | d50 error (of growth) | d90 error | PSD L1 | mean volume error (of growth) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print("| %s | %s | %.0f | %.2f | %d | %.3f | %.3f | %+.1f %% | %+.1f %% | %.3f | %+.1f %% |" % (row[:7] + (100 * row[7], 100 * row[8], row[9], 100 * row[10])))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 5))
        for kind, mk in (("reference", "s"), ("fixed", "o"), ("triggered", "^")):
            sel = [row for row in rows if row[0].startswith(kind)]
            ys = [100 * abs(row[7]) if np.isfinite(row[7]) else 100 * abs(row[10]) for row in sel]
            ax.scatter([row[2] for row in sel], ys, marker=mk, label=kind)
            for row, y in zip(sel, ys):
                ax.annotate(row[0], (row[2], y), fontsize=7)
        if np.isfinite(spread):
            ax.axhline(100 * spread, ls="--", color="grey", label="the reference's seed spread")
        if np.isfinite(kerr):
            ax.axhline(100 * kerr, ls="-.", color="green", label="the kernels' statistical error bar")
        ax.axhline(2, ls=":", color="red", label="target 2 % of the growth")
        ax.axvline(wall_ref / 5, ls=":", color="black", label="1/5 of the reference's wall time")
        ax.set(xscale="log", xlabel="wall time (s)", ylabel="|d50 error| (or mean volume's) in % of the reference's growth",
               title="coupling: accuracy against cost")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "coupling.png"), dpi=110)
    except ImportError:
        print("(plot skipped: python3-matplotlib missing)", file=sys.stderr)
    if lost_ref > 0.01:
        print(f"the reference lost up to {100 * lost_ref:.1f} % of its solid volume beyond the grid's last class: its d50 is not the bed's, "
              "and the case cannot judge the schemes (a grid with more classes, and a DEM that carries granules that large, are needed)")
        print(f"coupling triggered: d50 error n/a (the reference lost {100 * lost_ref:.0f} % of its volume off the grid) at n/a s "
              f"(reference {wall_ref:.0f} s)")
        return
    trig = [row for row in rows if row[0].startswith("triggered") and row[1] == "complete"]
    if not trig:
        sys.exit("coupling_report: no complete triggered run")
    # Triggered runs repeated with other DEM seeds (triggered-X-sK, bench/coupling.sh --trigger-seeds): each
    # threshold is judged on its seeds' mean error and mean wall time, its spread shown.
    groups = {}
    for row in trig:
        m = re.match(r"^(triggered-[0-9.]+)(-s[0-9]+)?$", row[0])
        groups.setdefault(m.group(1) if m else row[0], []).append(row)
    if any(len(g) > 1 for g in groups.values()):
        print("| triggered, over seeds | seeds | wall (s, mean) | d50 error (of growth): mean | its spread (sd) | the runs |")
        print("|---|---|---|---|---|---|")
        merged = []
        for name, g in groups.items():
            es = [row[7] for row in g]
            sd = np.std(es, ddof=1) if len(es) > 1 else float("nan")
            print(f"| {name} | {len(g)} | {np.mean([row[2] for row in g]):.0f} | {100 * np.mean(es):+.1f} % | {100 * sd:.1f} % | "
                  + " / ".join(f"{100 * e:+.1f}" for e in es) + " |")
            merged.append((f"{name} (mean of {len(g)} seeds)", "complete", float(np.mean([row[2] for row in g])), float("nan"), 0, 0.0, 0.0,
                           float(np.mean(es)), 0.0, 0.0, float(np.mean([row[10] for row in g]))))
        trig = merged
    cheap = [row for row in trig if row[2] <= wall_ref / 5]
    def err(row):
        return abs(row[7]) if np.isfinite(row[7]) else abs(row[10]) if np.isfinite(row[10]) else row[9]
    best = min(cheap, key=err) if cheap else min(trig, key=lambda row: row[2])
    e = f"{100 * best[7]:+.1f} %" if np.isfinite(best[7]) else "n/a (the reference's d50 did not grow)"
    d50_0 = np.mean([r["d50_0"] for r in refs])
    tol = max(0.02, spread if np.isfinite(spread) else 0.0)
    doubled = d50_ref >= 2 * d50_0
    met = doubled and np.isfinite(best[7]) and abs(best[7]) <= tol and best[2] <= wall_ref / 5
    print(f"target (|E| <= {100 * tol:.1f} % = max(2 %, seed spread), W <= R/5 = {wall_ref / 5:.0f} s, d50 doubled: "
          f"x{d50_ref / max(d50_0, 1e-300):.2f}): {'met' if met else 'NOT met'}")
    seeds_note = best[0][best[0].find(" (mean"):] if " (mean" in best[0] else ""
    print(f"coupling triggered: d50 error {e} at {best[2]:.0f} s (reference {wall_ref:.0f} s){seeds_note}")


if __name__ == "__main__":
    main()
