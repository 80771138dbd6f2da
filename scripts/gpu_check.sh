#!/usr/bin/env bash
# The GPU check: builds nn, its tests and vggt_benchmark against the GPU
# machine's own torch, runs the parity tests on CUDA and the VGGT-1B
# benchmark, and writes everything to one results file. See docs/toolchain.md.
#
#   scripts/gpu_check.sh prepare
#       Here, on a machine with Debian's packages: fills build-gpu-deps/
#       (ignored by git) with what a bare GPU machine lacks: GoogleTest's
#       sources, nlohmann_json's headers and CMake package, the test fixtures
#       and, if fetched beforehand into build-gpu-deps/vggt-official, the
#       official Python VGGT for the side-by-side timing.
#   scripts/gpu_check.sh [RESULTS_FILE]
#       There (an NVIDIA GPU, CUDA 13, CMake, PyTorch 2.11 under python3, no
#       -dev packages, no network), after build-gpu-deps/ was carried along.
#       RESULTS_FILE defaults to $OUT/gpu_check.txt, else build-gpu/gpu_check.txt.
#       Budget: under 8 minutes on an H100 with 16 cores.
#       GPU_CHECK_TEST_DEVICE=cpu runs the tests on the CPU instead (to
#       exercise the script on a machine without a GPU).
set -uo pipefail
cd "$(dirname "$0")/.."
deps=$PWD/build-gpu-deps

prepare() {
  set -e
  rm -rf "$deps"
  mkdir -p "$deps/json/include" "$deps/json/share/cmake" "$deps/shared/fixtures"
  cp -r /usr/src/googletest "$deps/googletest"
  cp -r /usr/include/nlohmann "$deps/json/include/"
  cp -r /usr/share/cmake/nlohmann_json "$deps/json/share/cmake/"
  # The fixtures the nn-only tests read, less the preprocessing ones (their
  # tests need io, which is not built there).
  cp -r ../shared/fixtures/vggt ../shared/fixtures/salad "$deps/shared/fixtures/"
  chmod -R u+w "$deps/shared"
  rm -rf "$deps"/shared/fixtures/vggt/preprocess*
  if [[ -d build-gpu-deps.official ]]; then
    cp -r build-gpu-deps.official "$deps/vggt-official"
  fi
  du -sh "$deps"
  echo "gpu_check: carry build-gpu-deps (and nothing else) to the GPU machine"
}

if [[ ${1:-} == prepare ]]; then
  prepare
  exit
fi

results=${1:-${OUT:+$OUT/gpu_check.txt}}
results=${results:-build-gpu/gpu_check.txt}
mkdir -p build-gpu "$(dirname "$results")"
exec > >(tee "$results") 2>&1
start=$SECONDS
step() { echo; echo "== $* ($((SECONDS - start)) s)"; }

step "machine"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
nproc
python3 -c 'import torch; print("torch", torch.__version__, "cuda", torch.version.cuda, "available", torch.cuda.is_available())'
[[ -d $deps/googletest ]] || { echo "gpu_check: build-gpu-deps/ is missing; run 'scripts/gpu_check.sh prepare' here and carry it"; exit 1; }
torch_root=$(python3 -c 'import os, torch; print(os.path.dirname(torch.__file__))') ||
  { echo "gpu_check: python3 has no torch"; exit 1; }
nvcc=$(command -v nvcc || echo /usr/local/cuda/bin/nvcc)
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
jobs=$(nproc)

step "GoogleTest from source"
cmake -S "$deps/googletest" -B build-gpu/googletest "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$PWD/build-gpu/prefix" -DBUILD_GMOCK=ON -Wno-dev >/dev/null &&
  cmake --build build-gpu/googletest -j "$jobs" >/dev/null &&
  cmake --install build-gpu/googletest >/dev/null || { echo "gpu_check: GoogleTest build failed"; exit 1; }

step "configure + build nn (VGGT_SLAM_NN_ONLY) against $torch_root"
cmake -S . -B build-gpu/nn "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DVGGT_SLAM_NN_ONLY=ON \
  "-DCMAKE_PREFIX_PATH=$torch_root;$torch_root/share/cmake;$PWD/build-gpu/prefix;$deps/json" \
  -DCMAKE_CUDA_COMPILER="$nvcc" -DTORCH_CUDA_ARCH_LIST=9.0 \
  -DVGGT_SLAM_SHARED_DIR="$deps/shared" || exit 1
cmake --build build-gpu/nn -j "$jobs" || { echo "gpu_check: build failed"; exit 1; }

step "tests (VGGT_SLAM_TEST_DEVICE=${GPU_CHECK_TEST_DEVICE:-cuda})"
VGGT_SLAM_TEST_DEVICE=${GPU_CHECK_TEST_DEVICE:-cuda} VGGT_SLAM_SHARED_DIR="$deps/shared" \
  ctest --test-dir build-gpu/nn --output-on-failure -j 4 -L "unit|parity" --timeout 300

step "VGGT-1B benchmark, bf16, 518x392 (ours)"
build-gpu/nn/benchmarks/vggt_benchmark --device cuda --precisions bf16,bf16-heads \
  --frames 16,32,64 --height 392 --width 518

# Issue 14's GPU goal: a SAM 3 query at the released size in <= 0.36 s.
if [[ -x build-gpu/nn/benchmarks/sam3_benchmark ]]; then
  for precision in bf16 fp32; do
    step "SAM 3 released size, one query, $precision, CUDA (ours)"
    timeout 240 build-gpu/nn/benchmarks/sam3_benchmark --config models/configs/sam3.json \
      --device cuda --precision "$precision" --repeats 5
  done
else
  step "SAM 3: not built (nn without PE-Core: no ICU or zlib headers)"
fi

if [[ -d $deps/vggt-official ]]; then
  step "VGGT-1B, official Python code, eager bf16 autocast, 518x392"
  PYTHONPATH="$deps/vggt-official" timeout 240 python3 - <<'PY'
import time, torch
from vggt.models.vggt import VGGT
torch.manual_seed(0)
model = VGGT(enable_point=False, enable_track=False).cuda().eval()
def run(frames):
    images = torch.rand(frames, 3, 392, 518, device="cuda")
    torch.cuda.synchronize(); torch.cuda.reset_peak_memory_stats()
    start = time.perf_counter()
    with torch.no_grad(), torch.autocast("cuda", dtype=torch.bfloat16):
        model(images)
    torch.cuda.synchronize()
    return 1e3 * (time.perf_counter() - start), torch.cuda.max_memory_allocated() / 2**30
run(2)
for frames in (16, 32, 64):
    try:
        ms, gib = run(frames)
        print(f"official bf16 S={frames:3d} total_ms {ms:9.1f} frames/s {1e3 * frames / ms:8.1f} peak_GiB {gib:6.2f}")
    except Exception as e:
        print(f"official bf16 S={frames} failed: {str(e)[:200]}")
PY
fi
step "done"
