#!/usr/bin/env bash
# The benchmark command: installs what is missing, builds (Release, build/),
# and runs the per-control-step benchmarks. Extra arguments go to Catch2.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" --target nmpc_bench
build/tests/bench/nmpc_bench "$@"
