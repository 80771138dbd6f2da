#include "vggt_slam/nn/precision.h"

#include <gtest/gtest.h>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

TEST(PrecisionTest, ParsesNamesAndRejectsOthers) {
  EXPECT_EQ(ParseComputeDevice("cuda"), ComputeDevice::kCuda);
  EXPECT_EQ(ParseComputeDevice("cpu"), ComputeDevice::kCpu);
  EXPECT_EQ(ParseComputeDevice("auto"), ComputeDevice::kAuto);
  EXPECT_EQ(ParsePrecision("bf16"), Precision::kBf16);
  EXPECT_EQ(ParsePrecision("fp16"), Precision::kFp16);
  EXPECT_EQ(ParsePrecision("fp32"), Precision::kFp32);
  EXPECT_THROW(ParseComputeDevice("gpu"), InputError);
  EXPECT_THROW(ParsePrecision("int8"), InputError);
  for (const char* name : {"auto", "fp32", "bf16", "fp16"}) {
    EXPECT_STREQ(PrecisionName(ParsePrecision(name)), name);
  }
}

TEST(PrecisionTest, AutoFollowsTheDevice) {
  const CpuFeatures none;
  CpuFeatures avx512;
  avx512.avx512_bf16 = true;
  CpuFeatures amx;
  amx.amx_bf16 = true;
  const auto cuda = ComputeDevice::kCuda, cpu = ComputeDevice::kCpu;
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cuda, 8, none),
            Precision::kBf16);
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cuda, 9, none),
            Precision::kBf16);
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cuda, 7, none),
            Precision::kFp16);
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cpu, 0, none), Precision::kFp32);
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cpu, 0, avx512),
            Precision::kBf16);
  EXPECT_EQ(ResolvePrecision(Precision::kAuto, cpu, 0, amx), Precision::kBf16);
  EXPECT_EQ(ResolvePrecision(Precision::kFp32, cuda, 9, none),
            Precision::kFp32);
  EXPECT_EQ(ResolvePrecision(Precision::kBf16, cpu, 0, none), Precision::kBf16);
  EXPECT_THROW(ResolvePrecision(Precision::kFp16, cpu, 0, avx512), InputError);
}

}  // namespace
}  // namespace vggt_slam
