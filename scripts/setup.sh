#!/usr/bin/env bash
# Installs what vggt-slam needs (only what is missing) and builds Release into
# build/ against libtorch 2.11 with CUDA, plus build-torch113/ (util, tensorio,
# nn and their tests only) against Debian's libtorch 1.13 CPU build, the
# fallback that must keep building. Safe to run repeatedly. See docs/toolchain.md.
#   scripts/setup.sh                      install + configure + build both
#   BUILD_DIR=b JOBS=1 scripts/setup.sh
#   CMAKE_ARGS="-DVGGT_SLAM_SANITIZE=ON" BUILD_DIR=build-asan scripts/setup.sh
#   VGGT_SLAM_TORCH=debian scripts/setup.sh   main build against libtorch 1.13
#   VGGT_SLAM_TORCH113_BUILD_DIR= scripts/setup.sh   skip the 1.13 build
# The torch wheel goes into a virtual environment that later clones on the
# same machine reuse: $VGGT_SLAM_TORCH_VENV, by default
# /opt/vggt-slam/torch-2.11.0 (root) or ~/.cache/vggt-slam/torch-2.11.0.
set -euo pipefail
cd "$(dirname "$0")/.."

readonly torch_version=2.11.0
packages=(
  build-essential cmake pkg-config python3-venv lld
  libeigen3-dev libceres-dev libsuitesparse-dev
  libopencv-dev libopenimageio-dev python3-imath openimageio-tools libflann-dev liblz4-dev libqhull-dev
  libtorch-dev nlohmann-json3-dev libcli11-dev libzip-dev libpng-dev libjpeg-dev libssl-dev libicu-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  colmap python3-open3d
  slurmctld slurmd slurm-client util-linux
  ffmpeg
)

sudo_cmd=()
[[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" \
    || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q "${missing[@]}"
else
  echo "setup: all Debian packages present"
fi

# --- libtorch 2.11 from the PyPI wheel ----------------------------------------
if [[ $(id -u) -eq 0 ]]; then
  default_venv=/opt/vggt-slam/torch-$torch_version
else
  default_venv=${XDG_CACHE_HOME:-$HOME/.cache}/vggt-slam/torch-$torch_version
fi
venv=${VGGT_SLAM_TORCH_VENV:-$default_venv}

# Prints the wheel's libtorch root (the folder holding lib/ and share/cmake/)
# when $venv has torch $torch_version, else nothing.
wheel_torch_root() {
  [[ -x $venv/bin/python ]] || return 0
  "$venv/bin/python" - "$torch_version" 2>/dev/null <<'EOF' || true
import importlib.util, os, sys
spec = importlib.util.find_spec("torch")
if spec is None:
    sys.exit(0)
root = os.path.dirname(spec.origin)
with open(os.path.join(root, "version.py")) as f:
    text = f.read()
if f"__version__ = '{sys.argv[1]}" in text or f'__version__ = "{sys.argv[1]}' in text:
    print(root)
EOF
}

find_nvcc() {
  command -v nvcc 2>/dev/null && return 0
  for candidate in /usr/local/cuda/bin/nvcc /usr/local/cuda-13.0/bin/nvcc; do
    [[ -x $candidate ]] && { echo "$candidate"; return 0; }
  done
  return 1
}

torch_cmake_args=()
torch_mode=${VGGT_SLAM_TORCH:-wheel}
if [[ $torch_mode == wheel ]]; then
  torch_root=$(wheel_torch_root)
  if [[ -z $torch_root ]]; then
    echo "setup: installing torch==$torch_version from PyPI into $venv (a few GB, once per machine)"
    if { [[ -x $venv/bin/pip ]] || python3 -m venv "$venv"; } &&
       "$venv/bin/pip" install -q --disable-pip-version-check "torch==$torch_version"; then
      torch_root=$(wheel_torch_root)
    fi
  else
    echo "setup: reusing torch $torch_version in $venv"
  fi
  nvcc=$(find_nvcc || true)
  if [[ -z $torch_root ]]; then
    echo "setup: WARNING: PyPI's torch==$torch_version could not be installed;" \
         "falling back to Debian's libtorch-dev (1.13, CPU only, no fused attention)"
    torch_mode=debian
  elif [[ -z $nvcc ]]; then
    echo "setup: WARNING: the torch wheel needs the CUDA toolkit's nvcc at configure time" \
         "and none was found; falling back to Debian's libtorch-dev (1.13, CPU only)"
    torch_mode=debian
  else
    # The wheel's own prefix first, so that neither Debian's Caffe2 config nor
    # its libtorch.so (libtorch-dev, kept for the 1.13 build) shadow the wheel.
    torch_cmake_args=("-DCMAKE_PREFIX_PATH=$torch_root;$torch_root/share/cmake"
                      "-DCMAKE_CUDA_COMPILER=$nvcc"
                      # Only the libtorch headers see CUDA; no kernel of ours is
                      # compiled, so one architecture keeps torch's CMake quiet.
                      "-DTORCH_CUDA_ARCH_LIST=9.0")
  fi
fi
[[ $torch_mode == debian ]] && echo "setup: building against Debian's libtorch 1.13 (CPU)"

build_dir=${BUILD_DIR:-build}
jobs=${JOBS:-$(nproc)}
# shellcheck disable=SC2086
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "${torch_cmake_args[@]}" ${CMAKE_ARGS:-}
cmake --build "$build_dir" -j "$jobs"
echo "setup: built into $build_dir/ (CLI: $build_dir/tools/vggt-slam)"

# --- the libtorch 1.13 fallback: nn and its parity tests -----------------------
torch113_dir=${VGGT_SLAM_TORCH113_BUILD_DIR-build-torch113}
if [[ -n $torch113_dir && $torch_mode == wheel ]]; then
  # Tests only: the benchmarks are for the primary build (CI time).
  cmake -S . -B "$torch113_dir" -DCMAKE_BUILD_TYPE=Release -DVGGT_SLAM_NN_ONLY=ON \
    -DVGGT_SLAM_BUILD_BENCHMARKS=OFF
  cmake --build "$torch113_dir" -j "$jobs"
  echo "setup: built nn against libtorch 1.13 into $torch113_dir/"
fi
