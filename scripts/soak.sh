#!/usr/bin/env bash
# The long soak: every controller but the Ipopt ones, without and with the
# torque limits, for 1,000,000 control steps each (about 3 hours of
# simulated time; the GP controllers a tenth of that), counting
# allocations, checking every torque and the tracking error
# (tests/control/no_allocation_test.cc, Soak.*). The test command runs the
# same test with 20,000 steps.
#   scripts/soak.sh [steps]
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-1000000}
case $steps in ''|*[!0-9]*) echo "soak.sh: steps must be a whole number, got '$steps'" >&2; exit 2;; esac
scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" --target nmpc_no_allocation_test
NMPC_SOAK_STEPS=$steps build/tests/nmpc_no_allocation_test --gtest_filter='Soak.*'
