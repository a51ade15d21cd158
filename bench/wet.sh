#!/usr/bin/env bash
# Wet-model benchmark (issue: wet granulation physics). Builds what it needs, runs configs/wba-quick.yaml
# and configs/dba-quick.yaml to their spray start (+ 0.02 s), then times WINDOW seconds of spraying each
# (default 0.05 s = 18500 steps of 2.7e-6 s). Prints the time per model term and the projected wall time of
# the full 44 s systems, then "thesis 44 s projected: WBA H h, DBA H h" (at the timed windows' rates); last line:
# "wet particle-steps/s: N" (every element present counted).
# Usage: bench/wet.sh [WINDOW]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh > /dev/null
build/bench/granulate_bench_wet "${1:-0.05}" configs/wba-quick.yaml configs/dba-quick.yaml
