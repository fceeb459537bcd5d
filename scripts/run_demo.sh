#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a result: installs what is missing, builds the
# tools and runs them on the bundled Kinect scan data/milk.pcd:
#   out/milk_pss.pcd   pss_project: x y z on the surface, exact normals, mean and principal curvatures
#   out/milk_mesh.ply  pss_mesh: the surface as a welded triangle mesh, open where the scan ends
#   out/milk.png       pss_render: the surface ray cast from the sensor's side, shaded by the exact normal
# Extra arguments go to pss_project (e.g. -radius 0.01, -operator orthogonal).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${PSS_BUILD_DIR:-$root/build}
jobs=$(nproc 2> /dev/null || echo 2)

bash "$root/scripts/install_deps.sh"
# Only the tools are needed here: tests and benchmarks stay out of the way (run_tests.sh turns them on).
PSS_BUILD_DIR=$build bash "$root/scripts/configure.sh" -DPSS_BUILD_TESTS=OFF -DPSS_BUILD_BENCH=OFF
cmake --build "$build" -j"$jobs" --target pss_project pss_mesh pss_render

mkdir -p "$root/out"
"$build/apps/pss_project" "$root/data/milk.pcd" "$root/out/milk_pss.pcd" "$@"
echo
"$build/apps/pss_mesh" "$root/data/milk.pcd" "$root/out/milk_mesh.ply"
echo
# The default camera sees a scan from its sensor's side, upright (y down in the sensor frame).
"$build/apps/pss_render" "$root/data/milk.pcd" "$root/out/milk.png" -shadows
echo
echo "Results:"
echo "  out/milk_pss.pcd   (pcl_viewer out/milk_pss.pcd -normals 5 -normals_scale 0.01)"
echo "  out/milk_mesh.ply  (pcl_viewer out/milk_mesh.ply)"
echo "  out/milk.png       (the rendered surface)"
