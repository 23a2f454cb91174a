#!/usr/bin/env bash
# The benchmark command: installs what is missing, builds (Release, build/),
# and runs
#   1. the per-control-step benchmarks of every controller (Catch2; extra
#      arguments go to it),
#   2. the horizon table of the paper's NMPC (nmpc_horizon_bench: condensed
#      against the OCP layer's Riccati SQP at horizons 10-80, converged and
#      real-time iteration, with and without torque limits), and the same
#      runs' instructions per step (scripts/horizon_counts.sh, callgrind),
#   3. the joints table (nmpc_joints_bench: the hand-written two-link arm
#      against URDF chains of 2, 3 and 7 joints: xdot and RK4 with their Jet
#      Jacobians, converged and real-time-iteration NMPC steps),
#   4. the examples' closed loops (their median and worst step), and the
#      compile time of each example file.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
examples="$(sed -n 's/^foreach(example \(.*\))$/\1/p' examples/CMakeLists.txt) panda_reach"
cmake --build build -j "$jobs" --target nmpc_bench nmpc_horizon_bench nmpc_joints_bench $examples
echo "== machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
echo "== per-step benchmarks (nmpc_bench)"
build/tests/bench/nmpc_bench "$@"
echo "== horizon table (nmpc_horizon_bench)"
build/tests/bench/nmpc_horizon_bench
echo "== instructions per step against the horizon (scripts/horizon_counts.sh)"
scripts/horizon_counts.sh
echo "== joints table (nmpc_joints_bench)"
build/tests/bench/nmpc_joints_bench
echo "== examples (their own closed loops)"
for e in $examples; do
  if [ -x "build/examples/$e" ]; then echo "-- $e"; "build/examples/$e"; fi
done
echo "== compile time of each example file (one translation unit, -j1, this machine)"
for e in $examples; do
  [ -x "build/examples/$e" ] || continue
  touch "examples/$e.cc"
  start=$(date +%s.%N)
  cmake --build build -j1 --target "$e" >/dev/null
  awk -v a="$start" -v b="$(date +%s.%N)" -v f="$e.cc" 'BEGIN { printf "%-24s %6.1f s\n", f, b - a }'
done
