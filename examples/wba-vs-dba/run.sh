#!/usr/bin/env bash
# The WBA / DBA study (README.md): four coupled runs, WBA and DBA each with static and dynamic compartments,
# two at a time on one thread each (a 2-core machine), then the side-by-side plots and the summary table.
#   examples/wba-vs-dba/run.sh [OUT]        (default OUT: runs/wba-vs-dba; an existing run is not overwritten)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/wba-vs-dba}
bin=build/app/granulate
[ -x "$bin" ] || scripts/build.sh
mkdir -p "$out"
run() {  # NAME: one coupled run, its wall time in OUT/NAME.time
  local t0=$SECONDS
  OMP_NUM_THREADS=1 "$bin" couple "examples/wba-vs-dba/$1.yaml" --out "$out/$1" --quiet > "$out/$1.out" 2>&1 || { echo "$1 failed: $out/$1.out"; tail -3 "$out/$1.out"; return 1; }
  echo $((SECONDS - t0)) > "$out/$1.time"
  echo "$1: $((SECONDS - t0)) s"
}
t0=$SECONDS
run wba-static & run wba-dynamic & wait
run dba-static & run dba-dynamic & wait
echo "four runs: $((SECONDS - t0)) s"
/usr/bin/python3 scripts/plot_coupled.py "$out"/wba-static "$out"/wba-dynamic "$out"/dba-static "$out"/dba-dynamic \
  --labels "WBA static,WBA dynamic,DBA static,DBA dynamic" --out "$out"
