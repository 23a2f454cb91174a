#!/usr/bin/env bash
# The main command: installs what is missing, builds the comparison program
# alone (Release, build/; not the tests), and runs the main job. Extra
# arguments go to the program.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" --target nmpc_compare
build/apps/nmpc_compare "$@"
