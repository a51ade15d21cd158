#!/usr/bin/python3
"""Helpers of bench/compare-liggghts.sh (docs/performance.md "Side by side with LIGGGHTS").

  liggghts.py data RUN.h5 OUT.data        the last snapshot of a granulate run as a LIGGGHTS read_data file
                                          (atom_style granular: id type diameter density x y z, and velocities);
                                          types follow the run's material names: api 1, binder 2 (steel, the
                                          walls, is type 3 in the input script)
  liggghts.py stl-ascii IN.stl OUT.stl   a binary STL as ASCII STL (LIGGGHTS 3.8's reader parses a binary file as text
                                          and stops on a stray quote byte: "Unbalanced quotes in input line")
  liggghts.py report OUT                  reads OUT/granulate-*/run.h5 and OUT/liggghts-*/log.*, prints the table
                                          of particle-steps/s, the physics comparison and the last line
                                            liggghts ratio: dry R (2 threads), R1 (1 thread); wet W (2 threads)

Speeds: granulate's are its "done:" line (steps x particles / wall time of the stepping loop, outputs
included); LIGGGHTS' are its "Loop time of T on P procs for N steps with M atoms" line (M N / T). Both
exclude reading the bed and building the meshes. The physics: the time averages over the window of the
translational kinetic energy, the mean particle speed and the impeller torque about the z axis (granulate's
run.h5 time series; LIGGGHTS' thermo rows at the same interval). Runs are folders CODE-SCENE-N-rK (N threads
or processes, round K); a scene other than "dry" (the wet variant) is reported the same way, with its bridges.
"""
import glob
import os
import re
import sys

import numpy as np


def write_data(run, out):
    import h5py

    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    with h5py.File(run, "r") as f:
        names = f.attrs["material_names"]
        names = (names.decode() if isinstance(names, bytes) else str(names)).split(",")
        snaps = sorted(f["snapshots"].keys())
        if not snaps:
            sys.exit(f"liggghts.py: {run}: no snapshot")
        s = f["snapshots"][snaps[-1]]
        ids = s["id"][()]
        mat = s["material"][()]
        r = s["radius"][()]
        x = s["position"][()]
        v = s["velocity"][()]
        w = s["angular_velocity"][()]
        cfg = f["config"][()]
        cfg = cfg.decode() if isinstance(cfg, bytes) else str(cfg)
    import yaml  # python3-yaml: the resolved configuration gives the densities

    c = yaml.safe_load(cfg)
    density = {m["name"]: float(m["density"]) for m in c["materials"]}
    types = {"api": 1, "binder": 2}
    for n in set(names[k] for k in mat):
        if n not in types:
            sys.exit(f"liggghts.py: material {n} has no LIGGGHTS type here (api, binder)")
    g = c["granulator"]
    R, H = float(g["bowl_radius"]), float(g["bowl_height"])
    with open(out, "w") as o:
        o.write(f"LIGGGHTS data file of {run} ({snaps[-1]}), written by bench/liggghts.py\n\n")
        o.write(f"{len(ids)} atoms\n3 atom types\n\n")
        o.write(f"{-R - 0.01:.6f} {R + 0.01:.6f} xlo xhi\n{-R - 0.01:.6f} {R + 0.01:.6f} ylo yhi\n{-0.01:.6f} {H + 0.01:.6f} zlo zhi\n\n")
        o.write("Atoms\n\n")
        for k in range(len(ids)):
            n = names[mat[k]]
            o.write(f"{ids[k] + 1} {types[n]} {2 * r[k]:.17g} {density[n]:.17g} {x[k, 0]:.17g} {x[k, 1]:.17g} {x[k, 2]:.17g}\n")
        o.write("\nVelocities\n\n")
        for k in range(len(ids)):
            o.write(f"{ids[k] + 1} {v[k, 0]:.17g} {v[k, 1]:.17g} {v[k, 2]:.17g} {w[k, 0]:.17g} {w[k, 1]:.17g} {w[k, 2]:.17g}\n")


def stl_ascii(src, dst):
    import struct

    data = open(src, "rb").read()
    if data[:5] == b"solid" and b"facet" in data[:400]:  # already ASCII
        open(dst, "wb").write(data)
        return
    n = struct.unpack_from("<I", data, 80)[0]
    if len(data) < 84 + 50 * n:
        sys.exit(f"liggghts.py: {src}: {n} triangles announced, {len(data)} bytes (a truncated binary STL?)")
    with open(dst, "w") as o:
        o.write("solid granulate\n")
        for k in range(n):
            v = struct.unpack_from("<12f", data, 84 + 50 * k)
            o.write(f"facet normal {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}\n outer loop\n")
            for j in range(3):
                o.write(f"  vertex {v[3 + 3 * j]:.9g} {v[4 + 3 * j]:.9g} {v[5 + 3 * j]:.9g}\n")
            o.write(" endloop\nendfacet\n")
        o.write("endsolid granulate\n")


def granulate_run(d):
    """Speed (particle-steps/s) and the time series of one granulate run folder."""
    import h5py

    log = open(d + ".out").read()
    m = re.search(r"done: .*?\(([0-9.e+]+) particle-steps/s\)", log)
    if not m:
        return None
    with h5py.File(os.path.join(d, "run.h5"), "r") as f:
        ts = f["timeseries"]
        r = {
            "speed": float(m.group(1)),
            "t": ts["time"][()],
            "ke": ts["kinetic_energy"][()],
            "v": ts["mean_speed"][()],
            "torque": ts["impeller_torque"][()],
        }
        if "bridges" in ts:  # the wet variant: bridges counted, and the geometric bound at the end
            r["bridges"] = ts["bridges"][()]
            snaps = sorted(f["snapshots"].keys()) if "snapshots" in f else []
            if snaps:
                g = f["snapshots"][snaps[-1]]
                r["bound"] = pairs_within_rupture(g["position"][()].reshape(-1, 3), g["radius"][()], film_of(d))
    return r


def film_of(d):
    """The film (x the sphere's volume) of a wet run, from its folder's scene (the LIGGGHTS input beside it)."""
    m = re.search(r"surfaceLiquidContentInitial scalar ([0-9.eE+-]+)", open(os.path.join(os.path.dirname(d), "in.wet")).read())
    return float(m.group(1))


def pairs_within_rupture(x, r, film, theta=1.0487):
    """Pairs whose gap is below the rupture distance of a bridge between them (Lian, (1 + theta/2) V^(1/3), V
    Shi & McCarthy's from both films): an upper bound of the bridges a code can hold at that moment."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2 * r.max() + (1 + theta / 2) * np.cbrt(2 * film * 4 / 3 * np.pi * r.max() ** 3), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    ri, rj = r[i], r[j]
    li, lj = film * 4 / 3 * np.pi * ri**3, film * 4 / 3 * np.pi * rj**3
    V = 0.5 * li * (1 - np.sqrt(1 - rj**2 / (ri + rj) ** 2)) + 0.5 * lj * (1 - np.sqrt(1 - ri**2 / (ri + rj) ** 2))
    gap = np.linalg.norm(x[i] - x[j], axis=1) - ri - rj
    return int(np.count_nonzero(gap < (1 + theta / 2) * np.cbrt(V)))


def read_dump(path):
    """Positions and radii of a LIGGGHTS `write_dump custom ... id type radius x y z`."""
    lines = open(path).read().splitlines()
    k = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
    a = np.array([[float(q) for q in l.split()] for l in lines[k + 1:] if l.strip()])
    return a[:, 3:6], a[:, 2]


def liggghts_run(d):
    """Speed and thermo rows (step atoms ke mean-speed torque-z) of one LIGGGHTS run folder."""
    log = open(os.path.join(d, "log.liggghts")).read()
    m = re.search(r"Loop time of ([0-9.e+]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    if not m:
        return None
    head = list(re.finditer(r"^\s*Step\s+Atoms.*$", log, re.M))
    if not head:
        return None
    lines = log[head[-1].start():].split("Loop time")[0].splitlines()
    ncol = len(lines[0].split())
    rows = []
    for line in lines[1:]:  # thermo rows: ncol numbers (warnings and other lines in between are skipped)
        p = line.split()
        try:
            if len(p) == ncol:
                rows.append([float(q) for q in p])
        except ValueError:
            continue
    a = np.array(rows)
    r = {"speed": int(m.group(4)) * int(m.group(3)) / float(m.group(1)), "t": a[:, 0] * 1e-5, "ke": a[:, 2], "v": a[:, 3], "torque": a[:, 4]}
    if os.path.exists(os.path.join(d, "end.dump")):
        x, rad = read_dump(os.path.join(d, "end.dump"))
        r["bound"] = pairs_within_rupture(x, rad, film_of(d))
    return r


def window_mean(r, key):
    """Time average over the window (trapezoid over the rows after t = 0: the start is the shared bed)."""
    t, y = r["t"], r[key]
    return float(np.trapz(y, t) / (t[-1] - t[0])) if len(t) > 1 else float("nan")


def report(out):
    res = {}
    for d in sorted(glob.glob(os.path.join(out, "granulate-*")) + glob.glob(os.path.join(out, "liggghts-*"))):
        if not os.path.isdir(d):
            continue
        name = os.path.basename(d)  # CODE-CASE-THREADS-rROUND
        code, case, threads, _ = name.split("-")
        r = granulate_run(d) if code == "granulate" else liggghts_run(d)
        if r is None:
            print(f"liggghts.py: {name}: no timing line (failed? see its log)", file=sys.stderr)
            continue
        res.setdefault((code, case, threads), []).append(r)
    quantities = (("ke", "kinetic energy"), ("v", "mean speed"), ("torque", "impeller torque"))
    med, means = {}, {}  # per (code, scene, threads): the median speed, the mean over runs of each window mean
    print("| code | scene | threads/processes | runs | particle-steps/s (median) | kinetic energy (J) | mean speed (m/s) | impeller torque (N m) |")
    print("|---|---|---|---|---|---|---|---|")
    for k in sorted(res):
        rs = res[k]
        med[k] = float(np.median([r["speed"] for r in rs]))
        means[k] = {q: float(np.mean([window_mean(r, q) for r in rs])) for q, _ in quantities}
        ke, v, tq = (means[k][q] for q, _ in quantities)
        print(f"| {k[0]} | {k[1]} | {k[2]} | {len(rs)} | {med[k]:.3g} | {ke:.4g} | {v:.4g} | {tq:.4g} |")
    for k in sorted(res):
        rs = res[k]
        if any("bound" in r for r in rs):
            counted = [window_mean(r, "bridges") for r in rs if "bridges" in r]
            bound = [r["bound"] for r in rs if "bound" in r]
            print(f"{k[1]}: {k[0]} {k[2]}: bridges {np.mean(counted):.0f} (window mean, counted)" if counted else f"{k[1]}: {k[0]} {k[2]}: bridges not exposed",
                  f"; pairs within the rupture distance at the end {np.mean(bound):.0f}")
    for case in sorted(set(k[1] for k in res)):
        a, b = means.get(("granulate", case, "2")), means.get(("liggghts", case, "2"))
        if not a or not b:
            continue
        for q, label in quantities:
            print(f"{case}: {label}: granulate {a[q]:.4g}, LIGGGHTS {b[q]:.4g}: {100 * (a[q] / b[q] - 1):+.1f} %")

    def ratio(case, n):
        a, b = med.get(("granulate", case, n)), med.get(("liggghts", case, n))
        return f"{a / b:.2f}" if a and b else "n/a"

    print(f"liggghts ratio: dry {ratio('dry', '2')} (2 threads), {ratio('dry', '1')} (1 thread); wet {ratio('wet', '2')} (2 threads)")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "data":
        write_data(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "stl-ascii":
        stl_ascii(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 3 and sys.argv[1] == "report":
        report(sys.argv[2])
    else:
        sys.exit(__doc__)
