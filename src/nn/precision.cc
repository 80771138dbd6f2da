#include "vggt_slam/nn/precision.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "vggt_slam/util/error.h"

namespace vggt_slam {

ComputeDevice ParseComputeDevice(const std::string& name) {
  if (name == "auto") return ComputeDevice::kAuto;
  if (name == "cpu") return ComputeDevice::kCpu;
  if (name == "cuda") return ComputeDevice::kCuda;
  VGGT_SLAM_THROW_INPUT("unknown device '" << name
                                           << "'; valid: auto, cpu, cuda");
}

Precision ParsePrecision(const std::string& name) {
  if (name == "auto") return Precision::kAuto;
  if (name == "fp32") return Precision::kFp32;
  if (name == "bf16") return Precision::kBf16;
  if (name == "fp16") return Precision::kFp16;
  VGGT_SLAM_THROW_INPUT("unknown precision '"
                        << name << "'; valid: auto, fp32, bf16, fp16");
}

const char* ComputeDeviceName(ComputeDevice device) {
  switch (device) {
    case ComputeDevice::kAuto:
      return "auto";
    case ComputeDevice::kCpu:
      return "cpu";
    case ComputeDevice::kCuda:
      return "cuda";
  }
  return "?";
}

const char* PrecisionName(Precision precision) {
  switch (precision) {
    case Precision::kAuto:
      return "auto";
    case Precision::kFp32:
      return "fp32";
    case Precision::kBf16:
      return "bf16";
    case Precision::kFp16:
      return "fp16";
  }
  return "?";
}

CpuFeatures DetectCpuFeatures() {
  CpuFeatures features;
#if defined(__x86_64__) || defined(__i386__)
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  if (!__get_cpuid(1, &eax, &ebx, &ecx, &edx)) return features;
  const bool osxsave = (ecx >> 27) & 1;
  if (!osxsave) return features;
  // Which register states the OS saves: AVX-512 needs opmask/ZMM (bits
  // 5-7), AMX needs the tile config and data (bits 17-18).
  unsigned xcr0_lo = 0, xcr0_hi = 0;
  __asm__("xgetbv" : "=a"(xcr0_lo), "=d"(xcr0_hi) : "c"(0));
  const bool avx512_state = (xcr0_lo & 0xE6) == 0xE6;
  const bool amx_state = ((xcr0_lo >> 17) & 3) == 3;
  if (!__get_cpuid_count(7, 0, &eax, &ebx, &ecx, &edx)) return features;
  const bool avx512f = (ebx >> 16) & 1;
  features.amx_bf16 = amx_state && ((edx >> 22) & 1);
  unsigned eax1 = 0, ebx1 = 0, ecx1 = 0, edx1 = 0;
  if (__get_cpuid_count(7, 1, &eax1, &ebx1, &ecx1, &edx1)) {
    features.avx512_bf16 = avx512_state && avx512f && ((eax1 >> 5) & 1);
  }
#endif
  return features;
}

Precision ResolvePrecision(Precision requested,
                           ComputeDevice resolved_device,
                           int cuda_compute_major,
                           const CpuFeatures& cpu) {
  const bool cuda = resolved_device == ComputeDevice::kCuda;
  if (requested == Precision::kFp16 && !cuda) {
    VGGT_SLAM_THROW_INPUT(
        "--precision fp16 needs a CUDA device; on the CPU use bf16 or fp32");
  }
  if (requested != Precision::kAuto) return requested;
  if (cuda)
    return cuda_compute_major >= 8 ? Precision::kBf16 : Precision::kFp16;
  return cpu.avx512_bf16 || cpu.amx_bf16 ? Precision::kBf16 : Precision::kFp32;
}

}  // namespace vggt_slam
