#!/usr/bin/env bash
# Multi-rate stepping, accuracy against cost (issue 11, "Skip what the scene does not need"): the quick WBA
# and DBA scenes (configs/wba-quick.yaml, configs/dba-quick.yaml, their full 0.5 s with the coupling
# statistics) at the reference step (simulation.bulk_steps 1) and at each multi-rate setting, for the same
# seeds. Runs go two at a time, one thread each (so every run sees the same load). Then
# bench/multirate_report.py compares every SPEC §7 diagnostic's time series, the balances and the coupling
# statistics (beta_ij, exchange) of each setting with the reference's seed-to-seed spread and writes
# OUT/multirate.md and OUT/multirate.csv. Last line:
#   "multirate: fastest passing setting bulk_steps N (speed-up S x)"  (or "multirate: no setting passes")
# The settings N > 1 run with the scenes' liquid.viscous_solve (auto: the dampers' network solve there).
# Batches with other seeds (the same binary) are judged together by
#   /usr/bin/python3 bench/multirate_report.py OUT OTHER_OUT...   (each run named once; the report into OUT)
# Usage: bench/multirate.sh [OUT] (default bench/out/multirate; an existing OUT is refused)
#        SETTINGS="1 4 8 16" SEEDS="1 2 3 4 5" SCENES="wba-quick dba-quick" JOBS=2
# Wall time: about 50 min here with the defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-bench/out/multirate}"
settings="${SETTINGS:-1 4 8 16}"
seeds="${SEEDS:-1 2 3 4 5}"
scenes="${SCENES:-wba-quick dba-quick}"
jobs="${JOBS:-2}"
if [ -e "$out" ]; then
  echo "error: $out exists; move it away or name another output folder" >&2
  exit 2
fi
scripts/build.sh > /dev/null
mkdir -p "$out/cfg" "$out/runs"
cp build/app/granulate "$out/granulate"  # one binary for every run, whatever is built meanwhile
for scene in $scenes; do
  for n in $settings; do
    for seed in $seeds; do
      name="$scene-n$n-s$seed"
      # seed, bulk_steps and threads set in the simulation section (replacing the scene's own); everything
      # else is the scene's.
      sed -e '/^  bulk_steps: /d' -e '/^  threads: /d' -e "s/^  seed: .*/  seed: $seed\n  bulk_steps: $n\n  threads: 1/" \
        "configs/$scene.yaml" > "$out/cfg/$name.yaml"
      echo "$name"
    done
  done
done > "$out/jobs.txt"
run_one() {
  local out="$1" name="$2"
  local t0 t1
  t0=$(date +%s.%N)
  if ! "$out/granulate" run "$out/cfg/$name.yaml" --out "$out/runs/$name" > "$out/runs/$name.log" 2>&1; then
    echo "error: run $name failed; see $out/runs/$name.log" >&2
    return 1
  fi
  t1=$(date +%s.%N)
  echo "$name $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')" >> "$out/walltimes.txt"
  echo "  $name done ($(tail -n 1 "$out/walltimes.txt" | cut -d' ' -f2) s)"
}
export -f run_one
echo "multirate: $(wc -l < "$out/jobs.txt") runs, $jobs at a time, into $out"
xargs -P "$jobs" -I{} bash -c 'run_one "$0" "$1"' "$out" {} < "$out/jobs.txt"
HDF5_USE_FILE_LOCKING=FALSE /usr/bin/python3 bench/multirate_report.py "$out"
