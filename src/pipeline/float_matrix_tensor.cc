#include "float_matrix_tensor.h"

#include <cstring>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

NamedTensor FloatMatrixTensor(const std::string& name,
                              const DescriptorMatrix& matrix) {
  NamedTensor tensor;
  tensor.name = name;
  tensor.dtype = DType::kF32;
  tensor.shape = {matrix.rows(), matrix.cols()};
  tensor.bytes.resize(static_cast<size_t>(matrix.size()) * sizeof(float));
  if (matrix.size() > 0) {
    std::memcpy(tensor.bytes.data(), matrix.data(), tensor.bytes.size());
  }
  return tensor;
}

DescriptorMatrix FloatMatrixFromView(const TensorView& view) {
  VGGT_SLAM_CHECK(view.dtype == DType::kF32 && view.shape.size() == 2,
                  "not an F32 matrix");
  DescriptorMatrix matrix(view.shape[0], view.shape[1]);
  if (matrix.size() > 0) std::memcpy(matrix.data(), view.data, view.num_bytes);
  return matrix;
}

}  // namespace vggt_slam
