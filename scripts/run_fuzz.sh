#!/usr/bin/env bash
# Builds the libFuzzer targets of test/fuzz with clang (-DPSS_BUILD_FUZZERS=ON: libFuzzer,
# AddressSanitizer, UndefinedBehaviorSanitizer) in ${PSS_FUZZ_BUILD_DIR:-build-fuzz} and runs
# each for ${PSS_FUZZ_RUNS:-30000} inputs (at most ${PSS_FUZZ_SECONDS:-60} s) with the fixed seed
# ${PSS_FUZZ_SEED:-1}, so that a CI run is repeatable, starting from the seed corpus in
# test/fuzz/corpus/<target>/ (never modified; new inputs go to the build directory).
# A crash, sanitizer report, leak, timeout (> 20 s per input) or out-of-memory fails the run;
# the input is kept in <build>/artifacts/. Called by run_tests.sh; runs on its own too.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_FUZZ_BUILD_DIR:-$root/build-fuzz}
seconds=${PSS_FUZZ_SECONDS:-60}
runs=${PSS_FUZZ_RUNS:-30000}
seed=${PSS_FUZZ_SEED:-1}
jobs=$(nproc 2> /dev/null || echo 2)
cc=${PSS_FUZZ_CC:-clang-14}
cxx=${PSS_FUZZ_CXX:-clang++-14}

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DPSS_BUILD_FUZZERS=ON -DPSS_BUILD_TESTS=OFF -DPSS_BUILD_APPS=OFF -DPSS_BUILD_BENCH=OFF
cmake --build "$build" -j"$jobs" --target fuzz_load_cloud fuzz_surface fuzz_cell_complex

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:fast_unwind_on_malloc=0"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1"
mkdir -p "$build/artifacts"
for target in load_cloud surface cell_complex; do
  work="$build/corpus/$target"
  mkdir -p "$work"
  # The surface and cell-complex targets run about ten times slower per input: a third of the
  # inputs keeps them well inside the time cap, so the whole run stays repeatable.
  target_runs=$runs
  case $target in surface | cell_complex) target_runs=$((runs / 3)) ;; esac
  echo "[run_fuzz] fuzz_$target: $target_runs inputs, seed $seed, at most ${seconds} s"
  OMP_NUM_THREADS=1 "$build/test/fuzz/fuzz_$target" -seed="$seed" -runs="$target_runs" -max_total_time="$seconds" \
    -timeout=20 -rss_limit_mb=2048 \
    -max_len=8192 -print_final_stats=1 -artifact_prefix="$build/artifacts/$target-" \
    "$work" "$root/test/fuzz/corpus/$target" < /dev/null
done
echo "[run_fuzz] no crashes"
