#!/usr/bin/env bash
# Multi-rate stepping, its speed (issue 11): bench/wet.sh's timed windows of spraying (the quick WBA and
# DBA scenes, WINDOW s from 0.22 s, both cores) with simulation.bulk_steps set to each setting in turn,
# alternating A, B, C, A, B, C over ROUNDS rounds on the same machine. Prints, per setting, the median wall
# time per simulated second of each scene, its ratio to bulk_steps 1, and the thesis projection the wet
# bench prints at that setting; last line:
#   "multirate speed-up: bulk_steps N1 x R1, N2 x R2 ... (WBA and DBA windows, against bulk_steps 1)"
# Usage: bench/multirate-timing.sh [WINDOW] (SETTINGS="1 4 8" ROUNDS=2)
set -euo pipefail
cd "$(dirname "$0")/.."
window="${1:-0.05}"
settings="${SETTINGS:-1 4 8}"
rounds="${ROUNDS:-2}"
scripts/build.sh > /dev/null
log=$(mktemp)
for r in $(seq 1 "$rounds"); do
  for n in $settings; do
    echo "round $r, bulk_steps $n" >&2
    GRANULATE_BENCH_BULK_STEPS=$n build/bench/granulate_bench_wet "$window" configs/wba-quick.yaml configs/dba-quick.yaml |
      sed "s/^/n=$n r=$r | /" >> "$log"
  done
done
/usr/bin/python3 - "$log" "$settings" <<'EOF'
import re, statistics, sys
log, settings = sys.argv[1], [int(s) for s in sys.argv[2].split()]
rate = {}    # (n, scene index) -> [wall s per simulated s]
proj = {}    # n -> [projection lines]
scene = {}
for line in open(log):
    m = re.match(r"n=(\d+) r=(\d+) \| (.*)", line.rstrip())
    if not m:
        continue
    n, body = int(m.group(1)), m.group(3)
    key = (n, m.group(2))
    if ": " in body and "elements at t" in body:
        scene[key] = scene.get(key, -1) + 1
    w = re.search(r"window ([\d.]+) s of spraying: (\d+) steps in ([\d.]+) s", body)
    if w:
        rate.setdefault((n, scene[key]), []).append(float(w.group(3)) / float(w.group(1)))
    if body.startswith("thesis 44 s projected"):
        proj.setdefault(n, []).append(body)
names = ["WBA", "DBA"]
parts = []
for n in settings:
    cells = []
    for s in (0, 1):
        med = statistics.median(rate[(n, s)])
        base = statistics.median(rate[(1, s)]) if (1, s) in rate else float("nan")
        cells.append(f"{names[s]} {med:.0f} s per simulated s (x{base / med:.2f})")
    print(f"bulk_steps {n}: " + ", ".join(cells) + "; " + " / ".join(proj.get(n, [])))
    if n != 1:
        ratios = [statistics.median(rate[(1, s)]) / statistics.median(rate[(n, s)]) for s in (0, 1)]
        parts.append(f"bulk_steps {n} x {min(ratios):.2f}")
print("multirate speed-up: " + ", ".join(parts) + " (WBA and DBA windows, against bulk_steps 1)")
EOF
rm -f "$log"
