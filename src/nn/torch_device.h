// Turning the device and precision options of precision.h into libtorch
// terms, shared by the networks of src/nn (VGGT, SALAD).
#pragma once

#include "torch_compat.h"
#include "vggt_slam/nn/precision.h"

namespace vggt_slam::nn {

// kAuto: CUDA when libtorch sees a device, else the CPU. Throws InputError
// for kCuda without a CUDA device.
ComputeDevice ResolveDevice(ComputeDevice requested);

// The compute capability major of the current CUDA device (0 on the CPU).
int CudaComputeMajor(ComputeDevice device);

// A resolved device and precision: which options ResolvePrecision picks.
struct TorchPlacement {
  ComputeDevice device = ComputeDevice::kCpu;
  Precision precision = Precision::kFp32;
  at::Device torch_device = at::kCPU;
  at::ScalarType compute_dtype = at::kFloat;  // of the low-precision matmuls
};
TorchPlacement ResolvePlacement(ComputeDevice device, Precision precision);

at::ScalarType ToScalarType(Precision precision);

}  // namespace vggt_slam::nn
