#!/usr/bin/env bash
# Scaling of time and memory with particle count (issue "Performance"; docs/performance.md "Scaling"): the
# built-in granulator of configs/dry-mix.yaml scaled by s = f^(1/3) in every length but the particles'
# (bowl, impeller, insertion region), holding f x 5458 particles (f = 1, 4, 16: 5458, 21832, 87328), at
# constant Froude number (rpm = 443 / sqrt(s)) and with the settling time scaled as a free fall's
# (0.2 s x sqrt(s)), so that each bed is in the same state when the impeller has run 0.05 s. Then
# bench/dem_dry.cpp times STEPS steps with 1 thread and with all threads, in one process per size (its
# peak resident memory is the process's, two copies of the system included: dem_dry measures on a copy).
# --shape wide scales the bowl in its radius alone (by f^(1/2)), the bed's depth, the gap between blade tip
# and wall and the blade tip's speed kept (rpm = 443 x 0.05256 / tip radius), the hub and blades' cross
# section and the settling as they are: the same flow per particle at every size (the same contacts per
# particle and the same fastest particle, hence the same list-build rate), so what is left of a rise in
# the time per particle-step is the engine's (the cube scaling deepens the bed and speeds the tip).
# Writes OUT/scaling.csv and OUT/scaling.png; last line:
#   scaling: N1 / N2 / N3 particles: T1 / T2 / T3 ns per particle-step (2 threads), peak memory M1 / M2 / M3 MiB
#   (K12 / K23 KiB per added particle)
# usage: bench/scaling.sh [--steps STEPS] [--factors "1 4 16"] [--shape cube|wide] [OUT]
#   (defaults 1000, "1 4 16", cube, bench/out/scaling)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=1000 factors="1 4 16" shape=cube
while [ $# -gt 0 ]; do
  case $1 in
    --steps) steps=$2; shift 2 ;;
    --factors) factors=$2; shift 2 ;;
    --shape) shape=$2; shift 2
      case $shape in cube|wide) ;; *) echo "bench/scaling.sh: --shape is cube or wide, not '$shape'" >&2; exit 2 ;; esac ;;
    -*) echo "bench/scaling.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
out=${1:-bench/out/scaling}
if [ -e "$out" ]; then echo "bench/scaling.sh: $out exists (remove it, or name another OUT)" >&2; exit 2; fi
[ -x build/bench/granulate_bench_dem ] || scripts/build.sh > /dev/null
mkdir -p "$out"
cp build/bench/granulate_bench_dem "$out/bench_dem"
for f in $factors; do
  /usr/bin/python3 - "$f" "$out/scene-$f.yaml" "$shape" <<'EOF'
import sys, yaml
f = float(sys.argv[1])
c = yaml.safe_load(open("configs/dry-mix.yaml"))
g = c["granulator"]
imp = g["impeller"]
wide = sys.argv[3] == "wide"
if wide:
    # The radius alone: f^(1/2) the floor's area at the same depth; the blade tip keeps its gap to the
    # wall and its speed.
    gap, tip0 = g["bowl_radius"] - imp["tip_radius"], imp["tip_radius"]
    g["bowl_radius"] *= f ** 0.5
    imp["tip_radius"] = g["bowl_radius"] - gap
    imp["rpm"] = imp["rpm"] * tip0 / imp["tip_radius"]
else:
    s = f ** (1.0 / 3.0)
    g["bowl_radius"] *= s
    g["bowl_height"] *= s
    for k in ("tip_radius", "clearance"):
        imp[k] *= s
    imp.update(blade_height=0.012 * s, blade_thickness=0.004 * s, hub_radius=0.012 * s, hub_height=0.026 * s)
    imp["rpm"] = 443 / s ** 0.5            # constant Froude number
    imp["start_time"] = 0.2 * s ** 0.5     # a free fall from the scaled height
for ins in c["particles"]["insert"]:
    ins["count"] = int(round(ins["count"] * f))
    cyl = ins["region"]["cylinder"]
    cyl["radius"] = g["bowl_radius"] - 0.0005
    if not wide:  # (the wide bowl keeps its heights)
        cyl["z_min"] *= s
        cyl["z_max"] = g["bowl_height"] - 0.0005
    ins["max_attempts"] = 20000
c["simulation"]["end_time"] = imp["start_time"] + 0.1
c.pop("output", None)
yaml.safe_dump(c, open(sys.argv[2], "w"), sort_keys=False)
EOF
  t0=$SECONDS
  "$out/bench_dem" "$out/scene-$f.yaml" "$steps" 1e-5 > "$out/run-$f.txt" 2>&1 || { echo "bench/scaling.sh: factor $f failed: $out/run-$f.txt" >&2; exit 1; }
  echo "factor $f: $((SECONDS - t0)) s: $(grep -E '^(scene|[0-9]+ threads?|speed-up)' "$out/run-$f.txt" | tr '\n' ' ')" >&2
done
/usr/bin/python3 - "$out" "$shape" $factors <<'EOF'
import re, sys
out, shape, factors = sys.argv[1], sys.argv[2], sys.argv[3:]
rows = []
for f in factors:
    txt = open(f"{out}/run-{f}.txt").read()
    n = int(re.search(r"(\d+) particles", txt).group(1))
    one = float(re.search(r"^1 thread: [\d.]+ s for \d+ steps, ([\d.e+]+) particle-steps/s", txt, re.M).group(1))
    m = re.search(r"^(\d+) threads: [\d.]+ s for \d+ steps, ([\d.e+]+) particle-steps/s", txt, re.M)
    threads, all_ = int(m.group(1)), float(m.group(2))
    mem = float(re.search(r"peak memory ([\d.]+) MiB", txt).group(1))
    rows.append((float(f), n, 1e9 / one, 1e9 / all_, threads, mem))
with open(f"{out}/scaling.csv", "w") as fh:
    fh.write("factor,particles,ns_per_particle_step_1_thread,ns_per_particle_step_all_threads,threads,peak_memory_mib,kib_per_particle\n")
    for f, n, t1, ta, th, mem in rows:
        fh.write(f"{f:g},{n},{t1:.2f},{ta:.2f},{th},{mem:.1f},{mem * 1024 / n:.2f}\n")
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    ns = [r[1] for r in rows]
    ax[0].plot(ns, [r[2] for r in rows], "o-", label="1 thread")
    ax[0].plot(ns, [r[3] for r in rows], "s-", label=f"{rows[0][4]} threads")
    ax[0].set_xscale("log"); ax[0].set_xlabel("particles"); ax[0].set_ylabel("ns per particle-step"); ax[0].set_ylim(bottom=0); ax[0].legend()
    ax[1].plot(ns, [r[5] for r in rows], "o-")
    ax[1].set_xlabel("particles"); ax[1].set_ylabel("peak resident memory, MiB")
    fig.suptitle("dry granulator scaled at constant Froude number, dt = 1e-5 s" if shape == "cube" else
                 "dry granulator widened (same depth and blade-tip speed), dt = 1e-5 s")
    fig.tight_layout(); fig.savefig(f"{out}/scaling.png", dpi=110)
except ImportError:
    print("matplotlib missing: no scaling.png")
for f, n, t1, ta, th, mem in rows:
    print(f"{n} particles: {t1:.1f} ns per particle-step (1 thread), {ta:.1f} ({th} threads); peak memory {mem:.1f} MiB ({mem * 1024 / n:.2f} KiB per particle)")
# Memory per particle from the differences between sizes (the process's fixed part, libraries and the
# mesh, drops out): equal figures mean memory linear in the particle count.
marg = [(b[5] - a[5]) * 1024 / (b[1] - a[1]) for a, b in zip(rows, rows[1:])]
j = lambda k, fmt: " / ".join(fmt % r[k] for r in rows)
print(f"scaling: {j(1, '%d')} particles: {j(3, '%.1f')} ns per particle-step ({rows[0][4]} threads), "
      f"peak memory {j(5, '%.0f')} MiB ({' / '.join('%.2f' % m for m in marg)} KiB per added particle)")
EOF
