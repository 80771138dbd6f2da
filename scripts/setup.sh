#!/usr/bin/env bash
# Installs the Debian packages vggt-slam needs (only those missing) and builds
# Release into build/. Safe to run repeatedly.
#   scripts/setup.sh            install + configure + build
#   BUILD_DIR=b JOBS=1 scripts/setup.sh
#   CMAKE_ARGS="-DVGGT_SLAM_SANITIZE=ON" BUILD_DIR=build-asan scripts/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libsuitesparse-dev
  libopencv-dev libopenimageio-dev python3-imath openimageio-tools libflann-dev liblz4-dev
  libtorch-dev nlohmann-json3-dev libcli11-dev libzip-dev libpng-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  colmap python3-open3d
)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" \
    || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q "${missing[@]}"
else
  echo "setup: all Debian packages present"
fi

build_dir=${BUILD_DIR:-build}
jobs=${JOBS:-$(nproc)}
# shellcheck disable=SC2086
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${CMAKE_ARGS:-}
cmake --build "$build_dir" -j "$jobs"
echo "setup: built into $build_dir/ (CLI: $build_dir/tools/vggt-slam)"
