#!/usr/bin/env bash
# The WBA / DBA study (README.md): four coupled runs, WBA and DBA each with static and dynamic compartments,
# two at a time on one thread each (a 2-core machine), then the side-by-side plots and the summary table.
# Each system's two runs start from one DEM start (`granulate couple --start-only`, 2 threads, then
# `--start-from`: the approach to coupling.window.start once, not twice; OUT/SYSTEM-start).
#   examples/wba-vs-dba/run.sh [--full] [OUT]
# Quick (default): the quick scenes' 0.3 s of spray, then 60 s of wet massing; OUT defaults to
# runs/wba-vs-dba. --full: the reference scenes (configs/wba.yaml, configs/dba.yaml: 42 s of spray at
# 274 g/min), then 15 min of wet massing (pbm.yaml's end_time 942 s, a window at least every 60 s); OUT
# defaults to runs/wba-vs-dba-full. An existing run in OUT is not overwritten (granulate couple refuses).
set -euo pipefail
cd "$(dirname "$0")/../.."
full=0
if [ "${1:-}" = "--full" ]; then full=1; shift; fi
default=runs/wba-vs-dba
if [ $full = 1 ]; then default=runs/wba-vs-dba-full; fi
out=${1:-$default}
bin=build/app/granulate
[ -x "$bin" ] || scripts/build.sh
mkdir -p "$out"
here=$PWD/examples/wba-vs-dba
if [ $full = 1 ]; then
  # The full study's configurations, derived from the quick ones: the reference scenes, their coupling
  # window at the spray's start (2 s), and the PBM to 42 s + 15 min.
  mkdir -p "$out/configs"
  sed -e 's/end_time: 60.3/end_time: 942/' -e 's/interval: 15}/interval: 60}/' "$here/pbm.yaml" > "$out/configs/pbm.yaml"
  for run in wba-static wba-dynamic dba-static dba-dynamic; do
    sed -e "s|scene: ../../configs/\(...\)-quick.yaml|scene: $PWD/configs/\1.yaml|" -e "s|pbm: pbm.yaml|pbm: $PWD/$out/configs/pbm.yaml|" \
        -e 's/window: {start: 0.2,/window: {start: 2.0,/' "$here/$run.yaml" > "$out/configs/$run.yaml"
  done
  cfgdir=$out/configs
else
  cfgdir=examples/wba-vs-dba
fi
start() {  # SYSTEM: the DEM start its static and dynamic runs share (same scene, seed and window.start), 2 threads
  local t0=$SECONDS
  OMP_NUM_THREADS=2 "$bin" couple "$cfgdir/$1-static.yaml" --out "$out/$1-start" --start-only --quiet > "$out/$1-start.out" 2>&1 ||
    { echo "$1-start failed: $out/$1-start.out"; tail -3 "$out/$1-start.out"; return 1; }
  echo $((SECONDS - t0)) > "$out/$1-start.time"
  echo "$1 start: $((SECONDS - t0)) s"
}
run() {  # NAME: one coupled run from its system's start, its wall time in OUT/NAME.time
  local t0=$SECONDS
  OMP_NUM_THREADS=1 "$bin" couple "$cfgdir/$1.yaml" --out "$out/$1" --start-from "$out/${1%-*}-start" --quiet > "$out/$1.out" 2>&1 ||
    { echo "$1 failed: $out/$1.out"; tail -3 "$out/$1.out"; return 1; }
  echo $((SECONDS - t0)) > "$out/$1.time"
  echo "$1: $((SECONDS - t0)) s"
}
t0=$SECONDS
status=0
for sys in wba dba; do
  if start $sys; then
    run $sys-static & a=$!; run $sys-dynamic & b=$!; wait $a || status=1; wait $b || status=1
  else
    status=1
  fi
done
echo "four runs: $((SECONDS - t0)) s (the two shared starts included)"
/usr/bin/python3 scripts/plot_coupled.py "$out"/wba-static "$out"/wba-dynamic "$out"/dba-static "$out"/dba-dynamic \
  --labels "WBA static,WBA dynamic,DBA static,DBA dynamic" --out "$out"
exit $status
