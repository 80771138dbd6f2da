// Filling a module tree's parameters (layers.h ParamList) from a checkpoint
// (safetensors or PyTorch zip, io/tensor_source.h), or with random values for
// benchmarks.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "layers.h"
#include "vggt_slam/io/tensor_source.h"

namespace vggt_slam::nn {

// Throws InputError unless `path` names an existing checkpoint file: when it
// is empty, "<model> needs a checkpoint (<flag>): <file_name> from <url>";
// otherwise "<flag> <path> is not an existing file".
void RequireCheckpointFile(const std::filesystem::path& path,
                           const std::string& model,
                           const std::string& flag,
                           const std::string& file_name,
                           const std::string& url);

// Checks that `file` holds exactly the parameters of `params`: every name
// present with a floating-point dtype (F32, F16, BF16) and the expected
// shape, and no other entry except those under `ignored_prefixes`. Throws
// InputError naming the file and the first few offenders of each kind.
// Allocates nothing.
void ValidateCheckpoint(const ParamList& params,
                        const TensorSource& file,
                        const std::vector<std::string>& ignored_prefixes,
                        const std::string& model_name);

// The dtype and device each parameter is materialised in.
struct Placement {
  at::ScalarType dtype = at::kFloat;
  at::Device device = at::kCPU;
};
using PlacementFn = std::function<Placement(const ParamSlot&)>;

struct LoadStats {
  int64_t num_tensors = 0;
  int64_t num_zero_copy = 0;  // views into the mapped file
  int64_t bytes_copied = 0;   // converted or moved to another device
};

// Validates (as above), then points every slot at its checkpoint tensor: a
// view into the memory-mapped file when the dtype matches, the device is the
// CPU and the data is aligned (the view keeps `file` alive), otherwise a
// converted copy. Parameters are read-only afterwards.
LoadStats LoadCheckpoint(const ParamList& params,
                         const std::shared_ptr<const TensorSource>& file,
                         const std::vector<std::string>& ignored_prefixes,
                         const std::string& model_name,
                         const PlacementFn& placement);

// Fills every slot with deterministic random values of a sensible scale
// (uniform +-1/sqrt(fan_in) for weights, zero biases, unit norms,
// `layer_scale` for LayerScale gammas, N(0, 0.02) for learned tokens).
void InitRandomWeights(const ParamList& params,
                       uint64_t seed,
                       double layer_scale,
                       const PlacementFn& placement);

}  // namespace vggt_slam::nn
