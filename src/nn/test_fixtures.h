// Test-only helpers for the parity tests against ../shared/fixtures/vggt.
#pragma once

#include <gtest/gtest.h>

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "torch_compat.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam::nn::testing {

inline std::filesystem::path FixturePath(const std::string& name) {
  return vggt_slam::testing::SharedPath("fixtures/vggt/" + name);
}

inline std::shared_ptr<const SafetensorsFile> OpenFixture(
    const std::string& name) {
  return SafetensorsFile::Open(FixturePath(name));
}

// A copy of a fixture tensor as an ATen tensor of the file's dtype.
inline at::Tensor FixtureTensor(const TensorSource& file,
                                const std::string& name) {
  const TensorView& view = file.Get(name);
  at::ScalarType type = at::kFloat;
  switch (view.dtype) {
    case DType::kF32:
      type = at::kFloat;
      break;
    case DType::kF64:
      type = at::kDouble;
      break;
    case DType::kI64:
      type = at::kLong;
      break;
    case DType::kU8:
      type = at::kByte;
      break;
    default:
      ADD_FAILURE() << name << ": unexpected dtype";
  }
  return at::from_blob(const_cast<std::byte*>(view.data),
                       view.shape,
                       at::TensorOptions().dtype(type))
      .clone();
}

inline double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  if (a.sizes() != b.sizes()) return INFINITY;
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>();
}

// Max |a - b| / (|b| + floor): a relative error that ignores values near 0.
inline double MaxRelDiff(const at::Tensor& a,
                         const at::Tensor& b,
                         double floor = 1.0) {
  const at::Tensor da = a.to(at::kDouble), db = b.to(at::kDouble);
  return ((da - db).abs() / (db.abs() + floor)).max().item<double>();
}

// Records a measured error in the test's XML output and prints it, so that
// reports can quote it.
inline void RecordError(const std::string& key, double value) {
  std::ostringstream text;
  text << std::setprecision(3) << value;
  ::testing::Test::RecordProperty(key, text.str());
  std::cout << "  " << key << " = " << text.str() << "\n";
}

}  // namespace vggt_slam::nn::testing
