#!/usr/bin/env bash
# The fuzz command: builds the libFuzzer targets of tests/fuzz with clang,
# AddressSanitizer and UBSan (build-fuzz/), and runs each for a bounded time
# on its seed corpus (tests/fuzz/corpus/<target>/); fails on any crash,
# leak or sanitizer report.
#   scripts/fuzz.sh            30 s per target (what .ci/run does)
#   scripts/fuzz.sh 3600       an hour per target
# New inputs found go to build-fuzz/corpus/<target>/ (the seeds are not
# modified); a crashing input is written to build-fuzz/crash-*.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
case $seconds in ''|*[!0-9]*) echo "fuzz.sh: seconds must be a whole number, got '$seconds'" >&2; exit 2;; esac
scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
CXX=clang++ CC=clang cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DNMPC_BUILD_FUZZERS=ON -DNMPC_BUILD_TESTS=OFF -DNMPC_BUILD_BENCHMARKS=OFF \
  -DNMPC_BUILD_APPS=OFF -DNMPC_WITH_IPOPT=OFF >/dev/null
cmake --build build-fuzz -j "$jobs"
for target in gp_file cli scenario_file urdf; do
  mkdir -p "build-fuzz/corpus/$target"
  echo "== fuzzing $target for $seconds s"
  # urdfdom leaks what it built when it refuses some files: tests/fuzz/urdfdom.supp.
  suppressions=
  [ "$target" = urdf ] && suppressions=suppressions=../tests/fuzz/urdfdom.supp
  (cd build-fuzz && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 LSAN_OPTIONS=$suppressions \
    "./tests/fuzz/nmpc_fuzz_$target" -max_total_time="$seconds" -max_len=4096 \
      -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      "corpus/$target" "../tests/fuzz/corpus/$target" 2>&1 | tail -n 12)
done
echo "== fuzzing: no crash in $seconds s per target"
