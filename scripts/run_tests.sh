#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to the whole test suite: installs what is missing,
# configures, builds everything (library, tools, tests, benchmarks) and runs ctest.
# Exits non-zero when any step or any test fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_BUILD_DIR:-$root/build}
jobs=$(nproc 2> /dev/null || echo 2)

bash "$root/scripts/install_deps.sh"
PSS_BUILD_DIR=$build bash "$root/scripts/configure.sh" -DPSS_BUILD_TESTS=ON -DPSS_BUILD_BENCH=ON -DPSS_BUILD_APPS=ON
cmake --build "$build" -j"$jobs"
ctest --test-dir "$build" --output-on-failure -j"$jobs" < /dev/null
