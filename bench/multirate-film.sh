#!/usr/bin/env bash
# Multi-rate stepping on the hard case (issue "Performance", docs/performance.md "The dampers' network
# solve"): the dense viscous film of the thesis' late spray. The dry-mix bed (configs/dry-mix.yaml: 5180 API
# + 278 binder spheres, r = 2 mm) settled in the mesh bowl, then every sphere wetted with a uniform film of
# the WBA binder solution (5.547 wt %, 0.05 Pa s; 0.01 x its volume), wall bridges on, the viscous forces at
# every capillary number, TIME s at 443 rpm: ~12000 bridges, all viscous, the regime in which the 44 s
# WBA run spends most of its time (11000-16000 bridges from 14 s on). The quick scenes of bench/multirate.sh
# carry ~1100.
#   reference: simulation.bulk_steps 1 at 2.70734e-6 s, and again at a step 1e-4 longer (the scene has no
#              seed: the two runs' difference is its chaotic spread);
#   each setting N of SETTINGS: bulk_steps N with liquid.viscous_solve pair and network.
# Two runs at a time, one thread each, from a copy of the binary. Compared over the samples in
# (T/2 + 0.01, T] s (the film's transient from the bed's start is over by then): the mean bridge count,
# the bridge force per API and the kinetic energy, each against the two reference runs' mean in units of
# their spread (the larger of their half-difference and 0.3 % of the mean for the count, 5 % for the force,
# 1.5 % for the kinetic energy: the spreads measured on this scene over four reference runs, 2026-12-21).
# Writes OUT/film.md and OUT/film.csv; last line
#   multirate film: bulk_steps N1 bridges E1 % force F1 % (network), ... (reference R s)
# usage: bench/multirate-film.sh [--time T] [--settings "4 8 16"] [--bed RUN.h5] [OUT]
#        (defaults 0.1, "4 8 16", a bed settled into OUT/settle, bench/out/multirate-film; ~6 min here)
set -euo pipefail
cd "$(dirname "$0")/.."
time_s=0.1 settings="4 8 16" bed=""
while [ $# -gt 0 ]; do
  case $1 in
    --time) time_s=$2; shift 2 ;;
    --settings) settings=$2; shift 2 ;;
    --bed) bed=$2; shift 2 ;;
    -*) echo "bench/multirate-film.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
out=${1:-bench/out/multirate-film}
[ -x build/app/granulate ] || scripts/build.sh > /dev/null
if [ -e "$out" ]; then echo "bench/multirate-film.sh: $out exists (remove it, or name another OUT)" >&2; exit 2; fi
mkdir -p "$out/cfg" "$out/runs"
cp build/app/granulate "$out/granulate"
bin=$(realpath "$out")/granulate
if [ -z "$bed" ]; then
  # The bed: dry-mix's insertion and materials, the bowl and lid as a mesh, the impeller at rest, 0.2 s.
  /usr/bin/python3 - configs/dry-mix.yaml "$out/cfg/settle.yaml" <<'EOF'
import sys, yaml
c = yaml.safe_load(open(sys.argv[1]))
c["simulation"]["end_time"] = 0.2
c["granulator"].update({"bowl_contact": "mesh", "bowl_segments": 72})
c["granulator"]["impeller"]["start_time"] = 1.0e9
c["output"].update({"interval": 0.2, "checkpoint_interval": 0})
yaml.safe_dump(c, open(sys.argv[2], "w"), sort_keys=False)
EOF
  echo "settling the bed (0.2 s, 2 threads)" >&2
  OMP_NUM_THREADS=2 "$bin" run "$out/cfg/settle.yaml" --out "$out/settle" --quiet > "$out/settle.out" 2>&1 ||
    { echo "settling failed: $out/settle.out" >&2; exit 1; }
  bed=$out/settle/run.h5
fi
bed=$(realpath "$bed")
scene() {  # NAME STEP BULK SOLVE: dry-mix's materials (every sphere wetted), its granulator (the bowl as a
           # mesh, the impeller turning from t = 0) and the settled bed with the film
  /usr/bin/python3 - configs/dry-mix.yaml "$out/cfg/$1.yaml" "$time_s" "$2" "$3" "$4" "$bed" <<'EOF'
import sys, yaml
src, dst, T, step, bulk, solve, bed = sys.argv[1:]
c = yaml.safe_load(open(src))
c["simulation"] = {"end_time": float(T), "timestep": float(step), "bulk_steps": int(bulk), "seed": 2024, "threads": 1}
for m in c["materials"]:  # every sphere an API of its own density (the film on all), no penetration
    m.update({"kind": "api", "washburn_constant": 0})
c["neighbor"] = {"skin": 0.0005}
c["granulator"].update({"bowl_contact": "mesh", "bowl_segments": 72, "export_stl": False})
c["granulator"]["impeller"]["start_time"] = 0
c["particles"] = {"from_file": [{"file": bed, "liquid": 3.351032164e-07, "concentration": 0.05547}]}  # 0.01 x the volume
c["output"] = {"interval": 0.01, "snapshots": False, "checkpoint_interval": 0}
c["liquid"] = {"density": 1000, "contact_angle": 1.0487, "wall_bridges": True, "viscous_capillary_number": 0,
               "viscous_solve": solve}
with open(dst, "w") as f:
    f.write("# bench/multirate-film.sh: the settled dry-mix bed with a 5.547 wt % film of 0.01 x each sphere's volume\n")
    yaml.safe_dump(c, f, sort_keys=False)
EOF
  echo "$1"
}
{
  scene reference 2.70734e-6 1 pair
  scene reference-p 2.70761e-6 1 pair
  for n in $settings; do scene "n$n-pair" 2.70734e-6 "$n" pair; scene "n$n-network" 2.70734e-6 "$n" network; done
} > "$out/jobs.txt"
run_one() {
  local out=$1 bin=$2 name=$3 t0 t1
  t0=$(date +%s.%N)
  if ! "$bin" run "$out/cfg/$name.yaml" --out "$out/runs/$name" --quiet > "$out/runs/$name.log" 2>&1; then
    echo "error: run $name failed; see $out/runs/$name.log" >&2
    return 1
  fi
  t1=$(date +%s.%N)
  echo "$name $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')" >> "$out/walltimes.txt"
  echo "  $name done" >&2
}
export -f run_one
echo "multirate film: $(wc -l < "$out/jobs.txt") runs, two at a time, into $out" >&2
xargs -P 2 -I{} bash -c 'run_one "$0" "$1" "$2"' "$out" "$bin" {} < "$out/jobs.txt"
HDF5_USE_FILE_LOCKING=FALSE /usr/bin/python3 - "$out" "$time_s" "$settings" <<'EOF'
import csv, os, sys
import h5py, numpy as np
out, T, settings = sys.argv[1], float(sys.argv[2]), [int(s) for s in sys.argv[3].split()]
walls = dict(line.split() for line in open(os.path.join(out, "walltimes.txt")))
def stats(name):
    with h5py.File(os.path.join(out, "runs", name, "run.h5"), "r") as f:
        ts = f["timeseries"]
        t = np.round(ts["time"][()] / 0.01) * 0.01  # nominal sample times (the configured interval)
        m = (t > T / 2 + 0.01 - 1e-9) & (t <= T + 1e-9)
        return {"bridges": float(np.mean(ts["bridges"][()][m])), "force": float(np.mean(ts["bridge_force_per_api"][()][m])),
                "ke": float(np.mean(ts["kinetic_energy"][()][m])), "wall": float(walls[name])}
ref = [stats("reference"), stats("reference-p")]
floor = {"bridges": 0.003, "force": 0.05, "ke": 0.015}
mu = {k: np.mean([r[k] for r in ref]) for k in floor}
sig = {k: max(abs(ref[0][k] - ref[1][k]) / 2, floor[k] * abs(mu[k])) for k in floor}
rows, md = [], ["# Multi-rate stepping on the dense viscous film", "",
    f"bench/multirate-film.sh {out}: {T} s at 443 rpm; means over ({T / 2 + 0.01:g}, {T:g}] s; z against the two "
    "reference runs' mean in units of their spread (floors 0.3 % / 5 % / 1.5 %).", "",
    "| run | wall (s) | mean bridges | z | force per API (mN) | z | kinetic energy (J) | z |", "|---|---|---|---|---|---|---|---|"]
for name in ["reference", "reference-p"] + [f"n{n}-{s}" for n in settings for s in ("pair", "network")]:
    r = stats(name)
    z = {k: (r[k] - mu[k]) / sig[k] for k in floor}
    rows.append({"run": name, **r, **{f"z_{k}": z[k] for k in floor}})
    md.append(f"| {name} | {r['wall']:.0f} | {r['bridges']:.0f} | {z['bridges']:+.1f} | {1e3 * r['force']:.2f} | {z['force']:+.1f} | "
              f"{r['ke']:.4f} | {z['ke']:+.1f} |")
with open(os.path.join(out, "film.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
    w.writeheader()
    w.writerows(rows)
cells = []
for n in settings:
    r = next(x for x in rows if x["run"] == f"n{n}-network")
    cells.append(f"bulk_steps {n} bridges {100 * (r['bridges'] / mu['bridges'] - 1):+.1f} % force {100 * (r['force'] / mu['force'] - 1):+.1f} %")
last = "multirate film: " + ", ".join(cells) + f" (network; reference {np.mean([x['wall'] for x in ref]):.0f} s)"
md += ["", last, ""]
open(os.path.join(out, "film.md"), "w").write("\n".join(md))
print("\n".join(md[:-2]))
print(last)
EOF
