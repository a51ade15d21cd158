#!/usr/bin/env bash
# DEM dry-granulator benchmark (issue: DEM core). Builds what it needs, settles configs/dry-mix.yaml,
# starts the impeller, then times steps at dt = 1e-5 s with 1 thread and with both cores.
# Last line: "particle-steps/s: N" (both cores). Usage: bench/dem-dry.sh [steps]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh > /dev/null
build/bench/granulate_bench_dem configs/dry-mix.yaml "${1:-3000}" 1e-5
