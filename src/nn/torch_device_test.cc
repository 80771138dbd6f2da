// Device resolution and the CUDA memory counters, on whatever this machine
// has: the CPU-only branches here, the CUDA ones on a GPU machine
// (scripts/gpu_check.sh).
#include "torch_device.h"

#include <gtest/gtest.h>

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

TEST(TorchDeviceTest, DescriptionNamesTheLibtorchVersion) {
  const std::string description = TorchBuildDescription();
  EXPECT_NE(description.find(TORCH_VERSION), std::string::npos) << description;
}

// Both branches assert: the CPU-only one here and in CI, the CUDA one on a
// GPU machine (scripts/gpu_check.sh).
TEST(TorchDeviceTest, CudaIsTheGpuOrRefusedInOneLine) {
  if (at::hasCUDA()) {
    EXPECT_EQ(ResolveDevice(ComputeDevice::kCuda), ComputeDevice::kCuda);
    return;
  }
  try {
    ResolveDevice(ComputeDevice::kCuda);
    FAIL() << "--device cuda was accepted without a GPU";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("--device cuda: ", 0), 0u) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find("--device cpu"), std::string::npos) << message;
  }
}

TEST(TorchDeviceTest, AutoFollowsWhatLibtorchSees) {
  EXPECT_EQ(ResolveDevice(ComputeDevice::kAuto),
            at::hasCUDA() ? ComputeDevice::kCuda : ComputeDevice::kCpu);
}

TEST(TorchDeviceTest, PeakCudaMemoryCountsAllocationsOrIsZero) {
  ResetPeakCudaMemory();
  SynchronizeCuda();
  if (!at::hasCUDA()) {
    EXPECT_EQ(PeakCudaMemoryBytes(), 0u);
    return;
  }
  const int64_t bytes = int64_t{64} << 20;
  {
    const at::Tensor block = at::empty(
        {bytes}, at::TensorOptions().dtype(at::kByte).device(at::kCUDA));
    SynchronizeCuda();
  }
  EXPECT_GE(PeakCudaMemoryBytes(), static_cast<size_t>(bytes));
}

TEST(TorchDeviceTest, CpuIsAlwaysAvailable) {
  const TorchPlacement placement =
      ResolvePlacement(ComputeDevice::kCpu, Precision::kFp32);
  EXPECT_EQ(placement.device, ComputeDevice::kCpu);
  EXPECT_EQ(placement.torch_device, at::Device(at::kCPU));
  EXPECT_EQ(placement.compute_dtype, at::kFloat);
}

}  // namespace
}  // namespace vggt_slam::nn
