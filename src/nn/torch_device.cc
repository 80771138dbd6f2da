#include "torch_device.h"

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"

#if defined(VGGT_SLAM_WITH_CUDA)
#include <ATen/cuda/CUDAContext.h>
#include <c10/cuda/CUDACachingAllocator.h>
#include <c10/cuda/CUDAFunctions.h>
#endif

namespace vggt_slam::nn {

at::ScalarType ToScalarType(Precision precision) {
  switch (precision) {
    case Precision::kBf16:
      return at::kBFloat16;
    case Precision::kFp16:
      return at::kHalf;
    default:
      return at::kFloat;
  }
}

ComputeDevice ResolveDevice(ComputeDevice requested) {
  const bool has_cuda = at::hasCUDA();
  if (requested == ComputeDevice::kCuda && !has_cuda) {
#if defined(VGGT_SLAM_WITH_CUDA)
    VGGT_SLAM_THROW_INPUT(
        "--device cuda: no CUDA device is visible (driver missing, "
        "CUDA_VISIBLE_DEVICES empty, or no GPU); use --device cpu or auto");
#else
    VGGT_SLAM_THROW_INPUT("--device cuda: this build uses "
                          << TorchBuildDescription()
                          << ", which cannot run on a GPU; rebuild against "
                             "the torch wheel (scripts/setup.sh) or use "
                             "--device cpu");
#endif
  }
  if (requested == ComputeDevice::kAuto) {
    if (has_cuda) return ComputeDevice::kCuda;
    // Once per process: a run may resolve the device for several networks.
    static const bool said = [] {
      LogInfo("--device auto: no CUDA device available, running on the CPU");
      return true;
    }();
    (void)said;
    return ComputeDevice::kCpu;
  }
  return requested;
}

int CudaComputeMajor(ComputeDevice device) {
#if defined(VGGT_SLAM_WITH_CUDA)
  if (device == ComputeDevice::kCuda) {
    return at::cuda::getCurrentDeviceProperties()->major;
  }
#else
  (void)device;
#endif
  return 0;
}

TorchPlacement ResolvePlacement(ComputeDevice device, Precision precision) {
  TorchPlacement placement;
  placement.device = ResolveDevice(device);
  placement.precision = ResolvePrecision(precision,
                                         placement.device,
                                         CudaComputeMajor(placement.device),
                                         DetectCpuFeatures());
  placement.torch_device = placement.device == ComputeDevice::kCuda
                               ? at::Device(at::kCUDA)
                               : at::Device(at::kCPU);
  placement.compute_dtype = ToScalarType(placement.precision);
  return placement;
}

}  // namespace vggt_slam::nn

namespace vggt_slam {

std::string TorchBuildDescription() {
#if defined(VGGT_SLAM_WITH_CUDA)
  return "libtorch " TORCH_VERSION " with CUDA";
#else
  return "libtorch " TORCH_VERSION " (CPU only)";
#endif
}

size_t PeakCudaMemoryBytes() {
#if defined(VGGT_SLAM_WITH_CUDA)
  if (!at::hasCUDA()) return 0;
  const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(
      c10::cuda::current_device());
  using StatType = c10::CachingAllocator::StatType;
  return static_cast<size_t>(
      stats.allocated_bytes[static_cast<size_t>(StatType::AGGREGATE)].peak);
#else
  return 0;
#endif
}

void ResetPeakCudaMemory() {
#if defined(VGGT_SLAM_WITH_CUDA)
  if (at::hasCUDA()) {
    c10::cuda::CUDACachingAllocator::resetPeakStats(
        c10::cuda::current_device());
  }
#endif
}

void SynchronizeCuda() {
#if defined(VGGT_SLAM_WITH_CUDA)
  if (at::hasCUDA()) c10::cuda::device_synchronize();
#endif
}

}  // namespace vggt_slam
