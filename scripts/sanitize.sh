#!/usr/bin/env bash
# Debug build with AddressSanitizer + UndefinedBehaviorSanitizer, then the unit tests and a fuzz smoke set
# (mutated shipped configurations through check and pbm, scripts/fuzz_smoke.py) under it.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DGRANULATE_SANITIZE=ON -DGRANULATE_WERROR=ON
cmake --build build-asan -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-asan --output-on-failure -j2 "$@"
/usr/bin/python3 scripts/fuzz_smoke.py build-asan/app/granulate --cases "${GRANULATE_FUZZ_CASES:-120}" --timeout 300
