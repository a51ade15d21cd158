#!/usr/bin/env bash
# PBM benchmark: run time against error for the constant-kernel case over grids, tolerances and methods.
# Writes bench/out/pbm.csv and bench/out/pbm.png. Last line:
# "pbm constant-kernel N=40 tau=100: <seconds> s, M0 error <e0>, M2 error <e2>"
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh > /dev/null
mkdir -p bench/out
out=$(build/bench/granulate_bench_pbm bench/out/pbm.csv)
/usr/bin/python3 scripts/plot_pbm_bench.py bench/out/pbm.csv bench/out/pbm.png >&2 || echo "(plot skipped: python3-matplotlib missing)" >&2
echo "$out"
