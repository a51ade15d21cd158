#!/usr/bin/env bash
# Configures and builds Granulate (Release) into build/. Extra arguments go to cmake.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DGRANULATE_WERROR=ON "$@"
cmake --build build -j"$(nproc)"
