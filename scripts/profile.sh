#!/usr/bin/env bash
# The instruction-count command: installs what is missing (valgrind with
# it), builds nmpc_compare (Release, build/), and counts with
# `valgrind --tool=callgrind` the instructions of the control steps
# (Prepare and Feedback, the state-to-torque work) over the first STEPS
# steps of the paper scenario at 20 % mismatch (the transient included),
# per controller, with and without the torque limits. For the real-time
# iterations it also counts the feedback phase alone; for ipopt_nmpc (by
# default OcpIpoptNmpc, OcpIpopt's condensed transcription) the share of
# the instructions inside MUMPS' own code, and ipopt_nmpc again as the
# paper-specific IpoptNmpc and by multiple shooting (OcpIpoptNmpc,
# Gauss-Newton and exact Hessians), through scenario files written on the
# fly. Instruction counts
# repeat from run to run where wall-clock times on a shared machine do not:
# they are what the docs compare designs by (docs/performance.md).
#
#   scripts/profile.sh [STEPS]      (default 100; about 5 min here)
set -euo pipefail
set -f  # no file-name globbing: the callgrind patterns hold '*'
shopt -s inherit_errexit  # a failed valgrind run inside $(...) stops the script
cd "$(dirname "$0")/.."
scripts/setup.sh
steps=${1:-100}
case $steps in '' | *[!0-9]*) echo "profile.sh: STEPS must be a whole number" >&2; exit 2 ;; esac
[ "$steps" -ge 1 ] || { echo "profile.sh: STEPS must be >= 1" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "profile.sh: valgrind is missing (apt-get install valgrind)" >&2; exit 2; }
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc 2>/dev/null || echo 2)" --target nmpc_compare
duration=$(awk -v n="$steps" 'BEGIN { printf "%.2f", n * 0.01 }')
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The functions that do a step's work: the NMPCs' real-time split
# (nmpc_compare's loop calls Prepare, then Feedback); the others' Step (their
# Feedback is the base class's call of Step). Callgrind toggles collection at
# each entry of a matched function: a matched function calling another
# matched one would turn it off. So the NMPCs' patterns name the controller
# classes on the arm (GaussNewtonNmpc<nmpc::TwoLinkArm>, OcpNmpc<...>), not
# OcpNmpc's solver (SqpSolver<...>::Prepare and ::Feedback, which it calls).
# (The looser '*Nmpc<*::Prepare(*' matched something around the loop and
# counted 80 instructions in all.)
nmpc_prepare='*Nmpc<nmpc::TwoLinkArm>::Prepare(*'
nmpc_feedback='*Nmpc<nmpc::TwoLinkArm>::Feedback(*'
step_functions() {
  case $1 in
    nmpc | nmpc_rti | gp_nmpc*) echo "$nmpc_prepare" "$nmpc_feedback" ;;
    *) echo '*::Step(*' ;;
  esac
}

# instructions <controller> <scenario> <toggle patterns...>: total Ir / steps.
instructions() {
  local controller=$1 scenario=$2; shift 2
  local toggles=()
  for t in "$@"; do toggles+=("--toggle-collect=$t"); done
  rm -f "$work/cg.out"
  local gp=()
  [ -n "${gp_dir:-}" ] && gp=(--gp-dir "$gp_dir")
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "${toggles[@]}" \
    build/apps/nmpc_compare --controllers "$controller" --scenario "$scenario" --mismatch 0.2 \
    --duration "$duration" --no-plots --out "$work/run" "${gp[@]}" >"$work/log" 2>&1 ||
    { echo "profile.sh: $controller on $scenario failed:" >&2; tail -5 "$work/log" >&2; exit 1; }
  local total
  total=$(sed -n 's/^summary: //p' "$work/cg.out")
  echo $(( total / steps ))
}

echo "== machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
echo "== instructions per control step (callgrind, first $steps steps, 20 % mismatch)"
printf '%-12s %-16s %14s %14s\n' controller scenario "whole step" "feedback"
for scenario in paper torque_limited; do
  for c in nmpc nmpc_rti mpc pd_id; do
    # shellcheck disable=SC2046  # the patterns are words
    whole=$(instructions "$c" "$scenario" $(step_functions "$c"))
    feedback=-
    case $c in *_rti) feedback=$(instructions "$c" "$scenario" "$nmpc_feedback") ;; esac
    printf '%-12s %-16s %14s %14s\n' "$c" "$scenario" "$whole" "$feedback"
  done
done
help=$(build/apps/nmpc_compare --help)
if [[ $help == *ipopt_nmpc* ]]; then
  echo "== ipopt_nmpc: instructions per step; the share of them inside MUMPS (dmumps_c,"
  echo "   inclusive: BLAS and libgfortran calls included) and inside its per-call"
  echo "   save/restore bookkeeping (dmumps_save_restore_structure, inclusive)"
  for scenario in paper torque_limited; do
    whole=$(instructions ipopt_nmpc "$scenario" '*::Step(*')
    inclusive=$(callgrind_annotate --inclusive=yes --threshold=100 "$work/cg.out" 2>/dev/null)
    share() {  # the inclusive percentage of the function named $1
      awk -v f="$1" '$0 ~ (":" f " ") { gsub(/[(%)]/, "", $2); print $2; exit }' <<<"$inclusive"
    }
    printf '%-12s %-16s %14s   MUMPS %s %%, save/restore %s %%\n' ipopt_nmpc "$scenario" \
      "$whole" "$(share dmumps_c)" "$(share __dmumps_save_restore_MOD_dmumps_save_restore_structure)"
  done
  # ipopt_nmpc's default above is OcpIpoptNmpc (the optimal-control
  # layer's problem by OcpIpopt's condensed transcription); the other
  # classes and transcriptions by a scenario file's
  # controllers.ipopt_nmpc.transcription (docs/ocp.md).
  echo "== ipopt_nmpc by the paper-specific IpoptNmpc (condensed), and by multiple"
  echo "   shooting on the optimal-control layer with the Gauss-Newton and the exact"
  echo "   Hessian (the exact one's share inside its Hessian, the second-order jets,"
  echo "   and inside MUMPS): instructions per step"
  printf '%-18s %-16s %14s\n' transcription scenario "whole step"
  for scenario in paper torque_limited; do
    limit=""
    [ "$scenario" = torque_limited ] && limit="torque_limit: [25, 7]"
    file="$work/${scenario}_condensed.yaml"
    printf 'name: %s_c\n%s\ncontrollers:\n  ipopt_nmpc: {transcription: condensed}\n' \
      "$scenario" "$limit" >"$file"
    printf '%-18s %-16s %14s\n' "condensed" "$scenario" "$(instructions ipopt_nmpc "$file" '*::Step(*')"
    for hessian in gauss-newton exact; do
      file="$work/${scenario}_ms_${hessian}.yaml"
      printf 'name: %s_ms\n%s\ncontrollers:\n  ipopt_nmpc: {transcription: multiple_shooting, hessian: %s}\n' \
        "$scenario" "$limit" "$hessian" >"$file"
      whole=$(instructions ipopt_nmpc "$file" '*::Step(*')
      if [ "$hessian" = exact ]; then
        inclusive=$(callgrind_annotate --inclusive=yes --threshold=100 "$work/cg.out" 2>/dev/null)
        hess=$(awk '/MultipleShooting::EvalHessian\(/ { gsub(/[(%)]/, "", $2); print $2; exit }' <<<"$inclusive")
        printf '%-18s %-16s %14s   Hessian %s %%, MUMPS %s %%\n' "ms, $hessian" "$scenario" "$whole" \
          "${hess:-?}" "$(share dmumps_c)"
      else
        printf '%-18s %-16s %14s\n' "ms, $hessian" "$scenario" "$whole"
      fi
    done
  done
  # gp_ipopt_nmpc by its default class and by IpoptNmpc. The GPs are
  # trained first without valgrind (under it the training alone takes
  # minutes) and loaded; max_cpu_time is raised, for under valgrind a GP
  # solve can pass Ipopt's 1 s a solve, and a solve cut by the clock would
  # make the count depend on the machine's load.
  echo "== gp_ipopt_nmpc: instructions per step by the default (OcpIpoptNmpc, condensed)"
  echo "   and by IpoptNmpc (condensed), max_cpu_time 1000 s"
  build/apps/nmpc_compare --controllers gp_ipopt_nmpc --mismatch 0.2 --duration 0.01 \
    --no-plots --out "$work/gp" >"$work/log" 2>&1 ||
    { echo "profile.sh: training the GPs failed:" >&2; tail -5 "$work/log" >&2; exit 1; }
  gp_dir="$work/gp/gp_models"
  printf '%-18s %-16s %14s\n' transcription scenario "whole step"
  for scenario in paper torque_limited; do
    limit=""
    [ "$scenario" = torque_limited ] && limit="torque_limit: [25, 7]"
    for transcription in auto condensed; do
      file="$work/${scenario}_gp_${transcription}.yaml"
      printf 'name: %s_%s\n%s\ncontrollers:\n  ipopt_nmpc: {transcription: %s, max_cpu_time: 1000}\n' \
        "$scenario" "$transcription" "$limit" "$transcription" >"$file"
      printf '%-18s %-16s %14s\n' "$transcription" "$scenario" \
        "$(instructions gp_ipopt_nmpc "$file" '*::Step(*')"
    done
  done
  gp_dir=""
fi
