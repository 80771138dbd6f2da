// Device and numeric-precision choices for running the networks.
#pragma once

#include <cstddef>
#include <string>

namespace vggt_slam {

enum class ComputeDevice { kAuto, kCpu, kCuda };
enum class Precision { kAuto, kFp32, kBf16, kFp16 };

// "auto" | "cpu" | "cuda" and "auto" | "fp32" | "bf16" | "fp16"; throw
// InputError naming the valid values otherwise.
ComputeDevice ParseComputeDevice(const std::string& name);
Precision ParsePrecision(const std::string& name);
const char* ComputeDeviceName(ComputeDevice device);
const char* PrecisionName(Precision precision);

// What this CPU offers for bfloat16 matmuls (cpuid + OS-enabled state).
struct CpuFeatures {
  bool avx512_bf16 = false;  // AVX512_BF16 dot products
  bool amx_bf16 = false;     // AMX tiles with BF16
};
CpuFeatures DetectCpuFeatures();

// The precision that "auto" means: on CUDA bf16 from compute capability 8
// on, fp16 below; on the CPU bf16 when it has native bf16 matmuls, else
// fp32. An explicit choice is returned as is, except that fp16 on the CPU is
// an InputError (libtorch has no fast CPU fp16 matmul).
Precision ResolvePrecision(Precision requested,
                           ComputeDevice resolved_device,
                           int cuda_compute_major,
                           const CpuFeatures& cpu);

// What libtorch was built with, e.g. "libtorch 2.11.0 with CUDA 13.0" or
// "libtorch 1.13.0 (CPU only)".
std::string TorchBuildDescription();

// The most bytes libtorch's CUDA allocator held for tensors on the current
// device since the process started or the last reset; 0 without CUDA.
size_t PeakCudaMemoryBytes();
void ResetPeakCudaMemory();
// Waits until all queued work on the current CUDA device is done (for
// timing); no-op without CUDA.
void SynchronizeCuda();

}  // namespace vggt_slam
