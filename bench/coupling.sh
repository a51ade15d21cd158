#!/usr/bin/env bash
# Coupling accuracy against cost (issue "Coupling, part 2"; docs/performance.md "Coupling"): the quick WBA
# case of examples/wba-vs-dba (dynamic compartments, solid x liquid PBM, the quick scene's 0.3 s of spray,
# then wet massing to END s) coupled
#   (a) reference: a DEM window at every 0.5 s of process time (triggers.interval 0.5; output every 0.5 s),
#       with SEEDS DEM seeds (its own spread),
#   (b) fixed-interval coupling at 1, 2.5 and 5 s,
#   (c) triggered coupling at 10 %, 25 % and 50 % mean-size change (and the spray's stop, a process event),
# two runs at a time on one thread each. Writes OUT/coupling.csv and OUT/coupling.png (error against wall
# time) via bench/coupling_report.py; last line:
#   coupling triggered: d50 error E at W s (reference R s)
# usage: bench/coupling.sh [--end END] [--seeds SEEDS] [--kernel wet-stokes|wet] [OUT]   (defaults 20, 3, wet, bench/out/coupling)
set -euo pipefail
cd "$(dirname "$0")/.."
end=20 seeds=3 kernel=wet
while [ $# -gt 0 ]; do
  case $1 in
    --end) end=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --kernel) kernel=$2; shift 2 ;;
    *) break ;;
  esac
done
out=${1:-bench/out/coupling}
[ -x build/app/granulate ] || scripts/build.sh > /dev/null
if [ -e "$out" ]; then echo "bench/coupling.sh: $out exists (remove it, or name another OUT)" >&2; exit 2; fi
mkdir -p "$out/configs"
src=$PWD/examples/wba-vs-dba
pbm() {  # NAME TRIGGERS: a PBM file for one variant
  sed -e "s/^triggers: .*/triggers: $2/" -e "s/^end_time: .*/end_time: $end/" "$src/pbm.yaml" > "$out/configs/pbm-$1.yaml"
}
couple() {  # NAME PBM SEED
  sed -e "s|scene: ../../configs/|scene: $PWD/configs/|" -e "s|pbm: pbm.yaml|pbm: pbm-$2.yaml|" -e "s/^kernel: .*/kernel: $kernel/" \
      "$src/wba-dynamic.yaml" > "$out/configs/$1.yaml"
  echo "dem_seed: $3" >> "$out/configs/$1.yaml"
}
runs=()
pbm ref "{interval: 0.5}"
for s in $(seq 1 "$seeds"); do couple "reference-s$s" ref $((2023 + s)); runs+=("reference-s$s"); done
for i in 1 2.5 5; do pbm "fixed-$i" "{interval: $i}"; couple "fixed-$i" "fixed-$i" 2024; runs+=("fixed-$i"); done
for m in 0.1 0.25 0.5; do pbm "triggered-$m" "{mean_size_change: $m}"; couple "triggered-$m" "triggered-$m" 2024; runs+=("triggered-$m"); done
one() {
  local t0=$SECONDS
  OMP_NUM_THREADS=1 build/app/granulate couple "$out/configs/$1.yaml" --out "$out/$1" --quiet > "$out/$1.out" 2>&1 || echo "$1 failed (exit $?): $out/$1.out" >&2
  echo "$1: $((SECONDS - t0)) s" >&2
}
for ((k = 0; k < ${#runs[@]}; k += 2)); do
  one "${runs[k]}" &
  if [ $((k + 1)) -lt ${#runs[@]} ]; then one "${runs[k + 1]}" & fi
  wait
done
/usr/bin/python3 bench/coupling_report.py "$out" "${runs[@]}"
