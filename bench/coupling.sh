#!/usr/bin/env bash
# Coupling accuracy against cost (issue "Coupling, part 2"; docs/performance.md "Coupling"): the quick WBA
# case of examples/wba-vs-dba (static compartments, solid x liquid PBM, kernel wet-stokes) with the quick
# scene's spray rate held to SPRAY_STOP s (default 0.75 s: 2.5x the quick scene's 0.3 s of liquid; the bed's
# d50 grows x5.3 by END = 2.2 s (x4.8 before the PBM sprayed whole droplets), nothing leaves the 12-class grid: docs/performance.md "Coupling",
# measurements 5 and 8), coupled
#   (a) reference: a DEM window at every REF s of process time (default 0.05 s; the PBM's output interval
#       too), with SEEDS DEM seeds (its own spread),
#   (b) fixed-interval coupling at 2, 5 and 10 x REF,
#   (c) triggered coupling at 10 %, 25 % and 50 % mean-size change (and the spray's stop, a process event),
# two runs at a time on one thread each, from a copy of the binary (a rebuild meanwhile changes nothing).
# Every run starts from a shared DEM start (`granulate couple --start-only`, then `--start-from`): the DEM's
# approach to coupling.window.start (settling, the impeller's start) is run once per DEM seed, first, and
# its wall time is printed apart and in no run's wall time (each run from it is bit-identical to one that
# runs the approach itself: docs/coupling.md "A shared DEM start").
# The scene is configs/wba-quick.yaml with safety.max_overlap_ratio 1.0 instead of 0.5: in this case 2 mm
# spheres squeezed by the impeller against granules of 16-32 particles' volume (the soft API, G = 1 MPa)
# pass half their radius at 0.2-0.3 m/s of approach, which stopped both references of a first attempt
# (docs/performance.md "Coupling"); a contact-law limit of single-sphere granules, not a numerical one.
# Then the first complete reference is replayed without the DEM (`granulate couple --replay`: equal to
# it to the solver tolerance) and NOISE times with its kernels' statistical noise (`--kernel-noise`): their
# spread is the error bar the kernels' counting statistics give d50. bench/coupling_report.py writes
# OUT/coupling.csv, OUT/coupling.png and the table; last line:
#   coupling triggered: d50 error E at W s (reference R s)
# usage: bench/coupling.sh [--end END] [--spray-stop S] [--ref REF] [--seeds SEEDS] [--noise NOISE] [--kernel K]
#                          [--classes N] [--liquid-classes M] [--pairs P] [--window W] [--settle TOL,MAX]
#                          [--trigger-seeds K] [--trigger KEY] [--thresholds "T1 T2 T3"] [OUT]
#        (defaults 2.2, 0.75, 0.05, 3, 8, wet-stokes, 12, 27, the couple file's coalescing_pairs, bench/out/coupling; --pairs:
#        coalescing_pairs all | liquid | liquid-share in every run; --window: the couple files' coupling.window, a YAML
#        flow map, e.g. "{start: 0.2, length: 0.025, max_relative_error: 0.1, max_length: 0.2}" (start must stay 0.2: the
#        shared starts); --settle: the couple files' settle_tolerance and settle_max (default theirs, 0.1 and 0.03 s);
#        --trigger-seeds K (<= SEEDS, default 1): each triggered run also with the DEM seeds 2 .. K (from their shared
#        starts), judged on the seeds' mean error and mean wall time (the report's "over seeds" table; the last line
#        then ends "(mean of K seeds)"); --trigger: the PBM trigger of the triggered runs (default mean_size_change;
#        d50_change, class_number_change, liquid_content_change, population_change: docs/config.md "triggers"), at
#        --thresholds (default "0.1 0.25 0.5"), each with the spray's stop; the size classes are the coupling's
#        and the PBM's grid, ratio 2 from the 2 mm sphere's class. 20 min here (2026-12-20) for the 3 starts and the 9 runs, two at a time.
#        Beyond ~2.4 s the DEM stops at its 1.0 r overlap guard: 2 mm spheres squeezed against granules of
#        10-13 mm radius; the earlier cases: --spray-stop 1 --end 1.4 --ref 0.025 --classes 8 --liquid-classes 22)
set -euo pipefail
cd "$(dirname "$0")/.."
end=2.2 spray_stop=0.75 ref=0.05 seeds=3 noise=8 kernel=wet-stokes classes=12 lclasses=27 pairs= window= settle= tseeds=1 trigger=mean_size_change thresholds="0.1 0.25 0.5"
while [ $# -gt 0 ]; do
  case $1 in
    --end) end=$2; shift 2 ;;
    --spray-stop) spray_stop=$2; shift 2 ;;
    --ref) ref=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --noise) noise=$2; shift 2 ;;
    --kernel) kernel=$2; shift 2 ;;
    --classes) classes=$2; shift 2 ;;
    --liquid-classes) lclasses=$2; shift 2 ;;
    --pairs) pairs=$2; shift 2 ;;
    --window) window=$2; shift 2 ;;
    --settle) settle=$2; shift 2 ;;
    --trigger-seeds) tseeds=$2; shift 2 ;;
    --trigger) trigger=$2; shift 2 ;;
    --thresholds) thresholds=$2; shift 2 ;;
    -*) echo "bench/coupling.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
out=${1:-bench/out/coupling}
[ -x build/app/granulate ] || scripts/build.sh > /dev/null
if [ -e "$out" ]; then echo "bench/coupling.sh: $out exists (remove it, or name another OUT)" >&2; exit 2; fi
mkdir -p "$out/configs"
cp build/app/granulate "$out/granulate"
{ cat configs/wba-quick.yaml; echo "safety: {max_overlap_ratio: 1.0}"; } > "$out/configs/scene.yaml"
bin=$(realpath "$out")/granulate
src=$PWD/examples/wba-vs-dba
x() { /usr/bin/python3 -c "print('%g' % ($1))"; }
pbm() {  # NAME TRIGGERS: a PBM file for one variant
  sed -e "s/^triggers: .*/triggers: $2/" -e "s/^end_time: .*/end_time: $end/" -e "s/^output_interval: .*/output_interval: $ref/" \
      -e "s/^grid: {v_min: 2.3695e-8, ratio: 2, classes: [0-9]*}/grid: {v_min: 2.3695e-8, ratio: 2, classes: $classes}/" \
      -e "s/^liquid_grid: {l_min: 1.0e-12, ratio: 2, classes: [0-9]*}/liquid_grid: {l_min: 1.0e-12, ratio: 2, classes: $lclasses}/" \
      "$src/pbm.yaml" > "$out/configs/pbm-$1.yaml"
}
couple() {  # NAME PBM SEED
  sed -e "s|scene: ../../configs/wba-quick.yaml|scene: scene.yaml|" -e "s|pbm: pbm.yaml|pbm: pbm-$2.yaml|" -e "s/^kernel: .*/kernel: $kernel/" \
      -e "s/^process: .*/process: {spray_start: 0, spray_stop: $spray_stop}/" \
      -e "s/classes: {v_min: 2.3695e-8, ratio: 2, count: [0-9]*}/classes: {v_min: 2.3695e-8, ratio: 2, count: $classes}/" "$src/wba-static.yaml" > "$out/configs/$1.yaml"
  echo "dem_seed: $3" >> "$out/configs/$1.yaml"
  if [ -n "$pairs" ]; then echo "coalescing_pairs: $pairs" >> "$out/configs/$1.yaml"; fi
  if [ -n "$window" ]; then sed -i "s|^  window: {start: 0.2, length: 0.05}|  window: $window|" "$out/configs/$1.yaml"; fi
  if [ -n "$settle" ]; then sed -i -e "s|^settle_max: .*|settle_max: ${settle#*,}|" -e "/^settle_max:/a settle_tolerance: ${settle%,*}" "$out/configs/$1.yaml"; fi
}
runs=()
declare -A start_of  # run -> the shared DEM start of its seed (start-sK: seed 2023 + K)
pbm ref "{interval: $ref}"
for s in $(seq 1 "$seeds"); do couple "reference-s$s" ref $((2023 + s)); runs+=("reference-s$s"); start_of[reference-s$s]=start-s$s; done
for m in 2 5 10; do i=$(x "$m * $ref"); pbm "fixed-$i" "{interval: $i}"; couple "fixed-$i" "fixed-$i" 2024; runs+=("fixed-$i"); start_of[fixed-$i]=start-s1; done
if [ "$tseeds" -gt "$seeds" ]; then echo "bench/coupling.sh: --trigger-seeds $tseeds exceeds --seeds $seeds (no shared start for the others)" >&2; exit 2; fi
for m in $thresholds; do
  pbm "triggered-$m" "{$trigger: $m}"; couple "triggered-$m" "triggered-$m" 2024; runs+=("triggered-$m"); start_of[triggered-$m]=start-s1
  for s in $(seq 2 "$tseeds"); do
    couple "triggered-$m-s$s" "triggered-$m" $((2023 + s)); runs+=("triggered-$m-s$s"); start_of[triggered-$m-s$s]=start-s$s
  done
done
two_at_a_time() {  # FUNCTION ITEM...: FUNCTION on each ITEM, two at a time, the next starting when either finishes
  local f=$1 running=0
  shift
  for r in "$@"; do
    if [ "$running" -ge 2 ]; then wait -n || true; running=$((running - 1)); fi
    "$f" "$r" &
    running=$((running + 1))
  done
  wait
}
start() {  # K: the DEM's approach for seed 2023 + K, once (its wall time in the log's "DEM start written" line)
  OMP_NUM_THREADS=1 "$bin" couple "$out/configs/reference-s$1.yaml" --out "$out/start-s$1" --start-only --quiet > "$out/start-s$1.out" 2>&1 ||
    echo "start-s$1 failed (exit $?): $out/start-s$1.out" >&2
}
one() {
  local t0=$SECONDS
  OMP_NUM_THREADS=1 "$bin" couple "$out/configs/$1.yaml" --out "$out/$1" --start-from "$out/${start_of[$1]}" --quiet > "$out/$1.out" 2>&1 ||
    echo "$1 failed (exit $?): $out/$1.out" >&2
  echo "$1: $((SECONDS - t0)) s" >&2
}
two_at_a_time start $(seq 1 "$seeds")
# The references, the longest, first.
two_at_a_time one "${runs[@]}"
# The kernels' error bar: the first complete reference (a reference the DEM's overlap guard stopped cannot be
# replayed) replayed on its own kernels, then with their noise.
replays=()
first=
for s in $(seq 1 "$seeds"); do
  if [ -f "$out/reference-s$s/couple.h5" ] && ! grep -q "^error:" "$out/reference-s$s.out"; then first=$s; break; fi
done
if [ -n "$first" ]; then
  ref1=reference-s$first
  "$bin" couple "$out/configs/$ref1.yaml" --replay "$out/$ref1" --out "$out/replay-s$first" --quiet > "$out/replay-s$first.out" 2>&1 ||
    echo "replay-s$first failed: $out/replay-s$first.out" >&2
  replays+=("replay-s$first")
  for k in $(seq 1 "$noise"); do
    "$bin" couple "$out/configs/$ref1.yaml" --replay "$out/$ref1" --out "$out/noise-$k" --kernel-noise "$k" --quiet > "$out/noise-$k.out" 2>&1 ||
      echo "noise-$k failed: $out/noise-$k.out" >&2
    replays+=("noise-$k")
  done
fi
/usr/bin/python3 bench/coupling_report.py "$out" "${runs[@]}" "${replays[@]}"
