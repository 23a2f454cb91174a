#!/usr/bin/env bash
# Instructions per control step of the paper's NMPC against the horizon:
# `valgrind --tool=callgrind` on `nmpc_horizon_bench --one ...`, counting
# only the controller's Prepare and Feedback (the state-to-torque work),
# over the first STEPS steps of the paper scenario (the transient
# included), for GaussNewtonNmpc (condensed) and OcpNmpc (riccati),
# converged and real-time iteration, with and without the torque limits,
# at horizons 10, 20, 40 and 80; then how the count grows from 40 to 80.
# Instruction counts repeat from run to run where wall-clock times on a
# shared machine do not (docs/ocp.md, "How the time grows with the horizon").
#
#   scripts/horizon_counts.sh [STEPS]   (default 1000, the whole run of the
#                                        medians; 3 min here; builds nothing: run
#                                        after scripts/bench.sh's build)
set -euo pipefail
set -f  # no file-name globbing: the callgrind patterns hold '*'
shopt -s inherit_errexit
cd "$(dirname "$0")/.."
steps=${1:-1000}
case $steps in '' | *[!0-9]*) echo "horizon_counts.sh: STEPS must be a whole number" >&2; exit 2 ;; esac
[ "$steps" -ge 10 ] || { echo "horizon_counts.sh: STEPS must be >= 10" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "horizon_counts.sh: valgrind is missing (scripts/setup.sh)" >&2; exit 2; }
bench=build/tests/bench/nmpc_horizon_bench
[ -x "$bench" ] || { echo "horizon_counts.sh: $bench is not built (scripts/bench.sh builds it)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The controllers' own phases on the arm (as scripts/profile.sh: a matched
# function calling another matched one would toggle collection off).
toggles=(--toggle-collect='*Nmpc<nmpc::TwoLinkArm>::Prepare(*'
         --toggle-collect='*Nmpc<nmpc::TwoLinkArm>::Feedback(*')
count() {  # count SOLVER MODE SCENARIO HORIZON: instructions per step
  rm -f "$work/cg.out"
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "${toggles[@]}" \
    "$bench" --one "$1,$2,$3" --horizons "$4" --steps "$steps" --passes 1 >"$work/log" 2>&1 ||
    { echo "horizon_counts.sh: $1,$2,$3 at $4 failed:" >&2; tail -5 "$work/log" >&2; exit 1; }
  local total
  total=$(sed -n 's/^summary: //p' "$work/cg.out")
  [ -n "$total" ] || { echo "horizon_counts.sh: no callgrind total for $1,$2,$3 at $4" >&2; exit 1; }
  awk -v t="$total" -v n="$steps" 'BEGIN { printf "%.1f", t / n / 1000 }'
}
echo "instructions per step, thousands (callgrind, the mean over the first $steps steps, Prepare + Feedback)"
printf "%-37s %10s %10s %10s %10s %9s\n" "solver, mode, scenario" 10 20 40 80 "80 / 40"
for scenario in paper torque_limited; do
  for mode in converged rti; do
    for solver in condensed riccati; do
      row=()
      for h in 10 20 40 80; do row+=("$(count "$solver" "$mode" "$scenario" "$h")"); done
      growth=$(awk -v a="${row[2]}" -v b="${row[3]}" 'BEGIN { printf "x%.2f", b / a }')
      printf "%-37s %10s %10s %10s %10s %9s\n" "$solver, $mode, $scenario" "${row[@]}" "$growth"
    done
  done
done
