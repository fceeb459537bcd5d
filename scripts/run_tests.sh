#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to the whole test suite: installs what is missing,
# configures, builds everything (library, tools, tests, benchmarks) and runs ctest; then the
# whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (run_sanitizers.sh,
# build-sanitize/) and the libFuzzer targets with a fixed seed and input count (run_fuzz.sh, build-fuzz/).
# PSS_SANITIZE_TESTS=0 skips the sanitizer pass, PSS_FUZZ_SECONDS=0 the fuzzing.
# Exits non-zero when any step or any test fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_BUILD_DIR:-$root/build}
jobs=$(nproc 2> /dev/null || echo 2)

bash "$root/scripts/install_deps.sh"
PSS_BUILD_DIR=$build bash "$root/scripts/configure.sh" -DPSS_BUILD_TESTS=ON -DPSS_BUILD_BENCH=ON -DPSS_BUILD_APPS=ON
cmake --build "$build" -j"$jobs"
ctest --test-dir "$build" --output-on-failure -j"$jobs" < /dev/null

if [[ ${PSS_SANITIZE_TESTS:-1} != 0 ]]; then
  start=$SECONDS
  bash "$root/scripts/run_sanitizers.sh"
  echo "[run_tests] sanitizer pass: $((SECONDS - start)) s"
fi
if [[ ${PSS_FUZZ_SECONDS:-60} != 0 ]]; then
  start=$SECONDS
  bash "$root/scripts/run_fuzz.sh"
  echo "[run_tests] fuzzing: $((SECONDS - start)) s"
fi
