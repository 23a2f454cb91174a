#!/usr/bin/env bash
# Compile time of each example file, alone (g++ -O3 -c, one translation unit),
# with this tree's headers and with those of an earlier commit, the two
# one after the other, their order swapped every round, so that a machine
# whose speed drifts affects both alike (use two rounds or more for that).
#
#   scripts/compile_time.sh [--memory] [REV [ROUNDS]]   (REV: default HEAD~1; ROUNDS: 2)
#
# Prints, per file and round, the user and wall seconds of each. Only the
# headers differ: the same compiler, flags and example source. Compare the
# pairs of one run, not runs on different days (docs/ocp.md).
#
# --memory: instead of the times, g++'s own account of the memory its
# garbage-collected heap allocated (-ftime-report's TOTAL, in MB), which
# does not drift with the machine's speed: a check of a change's size on a
# machine too noisy to time it (it follows the front end's work, the
# templates instantiated, more than the optimiser's). One round then: the
# figure is the same every time. g++ only (clang has no such total).
set -euo pipefail
cd "$(dirname "$0")/.."
memory=0
if [ "${1:-}" = --memory ]; then memory=1; shift; fi
rev="${1:-HEAD~1}"
rounds="${2:-2}"
old="$(mktemp -d)"
trap 'rm -rf "$old"' EXIT
git archive "$rev" lib/include | tar -x -C "$old"
examples="$(sed -n 's/^foreach(example \(.*\))$/\1/p' examples/CMakeLists.txt) panda_reach"
flags=(-O3 -DNDEBUG -std=gnu++17 -isystem /usr/include/eigen3 -isystem /usr/include/urdfdom
       -DNMPC_PANDA_URDF=\"\")  # the path panda_reach.cc is built with; unused here
one() {  # $1 include dir, $2 file; prints "user wall" (or "MB"), or stops the script
  local extra=()
  if (( memory )); then extra=(-ftime-report); fi
  if ! /usr/bin/time -f "%U %e" -o "$old/time" "${CXX:-c++}" "${flags[@]}" \
      ${extra[@]+"${extra[@]}"} -I"$1" -c "$2" -o "$old/x.o" 2> "$old/report"; then
    cat "$old/report" >&2
    echo "compile_time.sh: $2 does not compile with the headers in $1" >&2
    return 2
  fi
  if (( memory )); then
    # " TOTAL : usr sys wall 1289M": the last field, in M (or k, G).
    local mb
    mb="$(awk '$1 == "TOTAL" { v = $NF; u = substr(v, length(v)); v += 0;
                               if (u == "k") v /= 1024; if (u == "G") v *= 1024;
                               printf "%.0f MB", v }' "$old/report")"
    if [ -z "$mb" ]; then
      echo "compile_time.sh: no memory total in ${CXX:-c++}'s -ftime-report (g++ only)" >&2
      return 2
    fi
    echo "$mb"
  else
    cat "$old/report" >&2  # the compiler's warnings, if any
    cat "$old/time"
  fi
}
echo "compile time, one example file alone: this tree against $rev ($(git rev-parse --short "$rev"))"
echo "machine: $(nproc) cores, $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1)"
if (( memory )); then
  printf '%-24s %5s %18s %18s\n' file round "$rev GC memory" "this GC memory"
  rounds=1  # the same figure every time
else
  printf '%-24s %5s %18s %18s\n' file round "$rev user/wall s" "this user/wall s"
fi
for e in $examples; do
  [ -f "examples/$e.cc" ] || continue
  for r in $(seq "$rounds"); do
    if (( r % 2 )); then  # odd rounds the earlier headers first, even rounds last
      a="$(one "$old/lib/include" "examples/$e.cc")"
      b="$(one lib/include "examples/$e.cc")"
    else
      b="$(one lib/include "examples/$e.cc")"
      a="$(one "$old/lib/include" "examples/$e.cc")"
    fi
    printf '%-24s %5d %18s %18s\n' "$e.cc" "$r" "$a" "$b"
  done
done
