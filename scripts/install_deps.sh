#!/usr/bin/env bash
# Installs the Debian 12 packages that building, running and testing PSS need.
# apt-get runs only when a package is missing (then `apt-get update` first). Needs root or sudo.
set -euo pipefail

packages=(
  cmake make g++ ccache pkg-config  # toolchain
  libpcl-dev                        # PCL 1.13 (pulls in Eigen, FLANN, Boost, VTK)
  libeigen3-dev libomp-dev          # Eigen, OpenMP
  libgtest-dev                      # unit tests
  libpng-dev                        # PNG reader of pss::io (loadRgbPng)
  libnanoflann-dev                  # header-only k-d tree of the kNN graph (private to pss_common)
  pcl-tools                         # pcl_viewer etc. to look at the results
  xvfb                              # X server in memory: the pss_viewer tests (xvfb-run -a)
  doxygen                           # API reference (the doc target; CI checks it builds without warnings)
  clang-14 libclang-rt-14-dev       # libFuzzer targets (scripts/run_fuzz.sh): clang, libFuzzer + sanitizer runtimes
  libopenmpi-dev openmpi-bin        # MPI of pss_tiles (tiled processing on a cluster; mpirun)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "[install_deps] all ${#packages[@]} packages are installed"
  exit 0
fi

echo "[install_deps] installing: ${missing[*]}"
sudo=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo > /dev/null || { echo "[install_deps] error: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update
"${sudo[@]}" apt-get install -y "${missing[@]}" < /dev/null
