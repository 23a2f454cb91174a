#!/usr/bin/env bash
# The test command: installs what is missing, builds, and runs every test,
# first in a Release build (build/), then with AddressSanitizer and
# UndefinedBehaviorSanitizer (build-asan/), then runs each libFuzzer target
# for 30 s (scripts/fuzz.sh, build-fuzz/). `scripts/test.sh --no-sanitize`
# skips the last two. The sanitizer build's debug information is -g1 (line
# tables: enough for the sanitizers' stack traces), which compiles the
# slowest files faster than -g does.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

jobs=$(nproc 2>/dev/null || echo 2)
sanitize=yes
[ "${1:-}" = "--no-sanitize" ] && sanitize=no

run_suite() {  # build-dir, extra cmake args...
  local dir=$1; shift
  cmake -S . -B "$dir" "$@" >/dev/null
  cmake --build "$dir" -j "$jobs"
  (cd "$dir" && ctest --output-on-failure -j "$jobs")
}

start=$(date +%s)
echo "== Release build and tests (build/)"
run_suite build -DCMAKE_BUILD_TYPE=Release
if [ $sanitize = yes ]; then
  echo "== AddressSanitizer + UBSan build and tests (build-asan/)"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    run_suite build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNMPC_SANITIZE=ON \
      -DNMPC_BUILD_BENCHMARKS=OFF -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG"
  echo "== libFuzzer targets, 30 s each (build-fuzz/)"
  scripts/fuzz.sh 30
fi
echo "== all tests passed in $(( $(date +%s) - start )) s"
