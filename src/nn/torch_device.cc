#include "torch_device.h"

#include "vggt_slam/util/error.h"

#if defined(VGGT_SLAM_WITH_CUDA)
#include <ATen/cuda/CUDAContext.h>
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
    VGGT_SLAM_THROW_INPUT(
        "--device cuda: no CUDA device is available (libtorch " TORCH_VERSION
        " built with"
        << (at::hasCUDA() ? "" : "out") << " CUDA support sees none)");
  }
  if (requested == ComputeDevice::kAuto) {
    return has_cuda ? ComputeDevice::kCuda : ComputeDevice::kCpu;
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
