// A float matrix (descriptors, embeddings) as a safetensors F32 (rows, cols)
// tensor and back: the one conversion of the cache and the embeddings file.
#pragma once

#include <string>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/io/tensor_source.h"

namespace vggt_slam {

NamedTensor FloatMatrixTensor(const std::string& name,
                              const DescriptorMatrix& matrix);

// The caller has checked that `view` is F32 with two dimensions.
DescriptorMatrix FloatMatrixFromView(const TensorView& view);

}  // namespace vggt_slam
