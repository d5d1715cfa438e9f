#!/usr/bin/env bash
# The whole test suite: configure, build, run every CTest test (unit, cli, bench-quick).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MG_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 600
