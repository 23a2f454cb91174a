#!/usr/bin/env bash
# Compile time of each example file, alone (g++ -O3 -c, one translation unit),
# with this tree's headers and with those of an earlier commit, the two
# one after the other, their order swapped every round, so that a machine
# whose speed drifts affects both alike (use two rounds or more for that).
#
#   scripts/compile_time.sh [REV [ROUNDS]]   (REV: default HEAD~1; ROUNDS: 2)
#
# Prints, per file and round, the user and wall seconds of each. Only the
# headers differ: the same compiler, flags and example source. Compare the
# pairs of one run, not runs on different days (docs/ocp.md).
set -euo pipefail
cd "$(dirname "$0")/.."
rev="${1:-HEAD~1}"
rounds="${2:-2}"
old="$(mktemp -d)"
trap 'rm -rf "$old"' EXIT
git archive "$rev" lib/include | tar -x -C "$old"
examples="$(sed -n 's/^foreach(example \(.*\))$/\1/p' examples/CMakeLists.txt) panda_reach"
flags=(-O3 -DNDEBUG -std=gnu++17 -isystem /usr/include/eigen3 -isystem /usr/include/urdfdom
       -DNMPC_PANDA_URDF=\"\")  # the path panda_reach.cc is built with; unused here
one() {  # $1 include dir, $2 file; prints "user wall", or stops the script
  if ! /usr/bin/time -f "%U %e" -o "$old/time" "${CXX:-c++}" "${flags[@]}" -I"$1" -c "$2" \
      -o "$old/x.o"; then
    echo "compile_time.sh: $2 does not compile with the headers in $1" >&2
    return 2
  fi
  cat "$old/time"
}
echo "compile time, one example file alone: this tree against $rev ($(git rev-parse --short "$rev"))"
echo "machine: $(nproc) cores, $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1)"
printf '%-24s %5s %18s %18s\n' file round "$rev user/wall s" "this user/wall s"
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
