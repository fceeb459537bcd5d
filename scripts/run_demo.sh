#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a result: installs what is missing, builds
# pss_project and projects the bundled Kinect scan data/milk.pcd onto its point set surface.
# Writes out/milk_pss.pcd: x y z on the surface, exact normals, mean curvature, principal
# curvatures. Extra arguments go to pss_project (e.g. -radius 0.01, -operator orthogonal).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_BUILD_DIR:-$root/build}
jobs=$(nproc 2> /dev/null || echo 2)

bash "$root/scripts/install_deps.sh"
# Only the tool is needed here: tests and benchmarks stay out of the way (run_tests.sh turns them on).
PSS_BUILD_DIR=$build bash "$root/scripts/configure.sh" -DPSS_BUILD_TESTS=OFF -DPSS_BUILD_BENCH=OFF
cmake --build "$build" -j"$jobs" --target pss_project

mkdir -p "$root/out"
"$build/apps/pss_project" "$root/data/milk.pcd" "$root/out/milk_pss.pcd" "$@"
echo
echo "Result: out/milk_pss.pcd (look at it with: pcl_viewer out/milk_pss.pcd -normals 5 -normals_scale 0.01)"
