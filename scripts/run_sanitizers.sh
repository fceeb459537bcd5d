#!/usr/bin/env bash
# The whole test suite once more, built with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DPSS_SANITIZE=ON) in ${PSS_SANITIZE_BUILD_DIR:-build-sanitize}. Any sanitizer report is
# fatal: the test that triggers it fails. Benchmarks are off; the consumer/install test
# (a third full configure and build) is left out. Called by run_tests.sh; runs on its own too.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_SANITIZE_BUILD_DIR:-$root/build-sanitize}
jobs=$(nproc 2> /dev/null || echo 2)

# Halt on the first report. Leak detection needs ptrace; where LeakSanitizer cannot run
# (some containers), it is switched off rather than failing every test.
leaks=1
probe=$(mktemp -d)
if printf 'int main(){return 0;}\n' > "$probe/p.c" && cc -fsanitize=address -o "$probe/p" "$probe/p.c" 2> /dev/null; then
  ASAN_OPTIONS=detect_leaks=1 "$probe/p" > /dev/null 2>&1 || leaks=0
fi
rm -rf "$probe"
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=$leaks:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1"
# Leaks inside system libraries (PCL's libpcl_surface under VTK, in pss_viewer) are suppressed.
export LSAN_OPTIONS="suppressions=$root/scripts/lsan_suppressions.txt:print_suppressions=0"
echo "[run_sanitizers] ASAN_OPTIONS=$ASAN_OPTIONS"
echo "[run_sanitizers] UBSAN_OPTIONS=$UBSAN_OPTIONS"
echo "[run_sanitizers] LSAN_OPTIONS=$LSAN_OPTIONS"

# -O1, as the sanitizers' documentation recommends: the instrumented test files compile in half
# the time of -O3 (56 s against 106 s of CPU for test_pss_reconstruction.cpp), which is most of
# this pass, and the tests still run at a usable speed.
PSS_BUILD_DIR=$build bash "$root/scripts/configure.sh" -DPSS_SANITIZE=ON -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG -fno-optimize-sibling-calls" -DPSS_BUILD_TESTS=ON -DPSS_BUILD_BENCH=OFF -DPSS_BUILD_APPS=ON
cmake --build "$build" -j"$jobs"
ctest --test-dir "$build" --output-on-failure -j"$jobs" -E '^consumer\.' < /dev/null
