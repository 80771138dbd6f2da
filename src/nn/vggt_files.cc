// The file-level parts of vggt.h that need no libtorch: where the weights
// live, the config fallback, and the prediction writer.
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace fs = std::filesystem;

fs::path DefaultWeightsDir() {
  if (const char* home = std::getenv("VGGT_SLAM_HOME"); home && *home) {
    return home;
  }
  if (const char* user_home = std::getenv("HOME"); user_home && *user_home) {
    return fs::path(user_home) / ".cache" / "vggt-slam";
  }
  return fs::path(".cache") / "vggt-slam";
}

fs::path ResolveVggtWeights(const fs::path& explicit_path,
                            const VggtConfig& config) {
  if (!explicit_path.empty()) {
    if (!fs::is_regular_file(explicit_path)) {
      VGGT_SLAM_THROW_INPUT("--model_path " << explicit_path.string()
                                            << " is not an existing file");
    }
    return explicit_path;
  }
  const fs::path path = DefaultWeightsDir() / config.weights.file_name;
  if (fs::is_regular_file(path)) return path;
  std::ostringstream hint;
  if (!config.weights.url.empty()) {
    hint << "; download it with models/download_vggt.sh (or fetch "
         << config.weights.url << " on a machine with internet access and "
         << "copy it there)";
  }
  VGGT_SLAM_THROW_INPUT("no weights for model '"
                        << config.name << "': place the checkpoint at "
                        << path.string()
                        << " (the folder is $VGGT_SLAM_HOME, default "
                           "~/.cache/vggt-slam) or pass --model_path"
                        << hint.str());
}

VggtConfig LoadVggtConfigOrDefault(const fs::path& model_config) {
  return model_config.empty() ? VggtConfig{} : LoadVggtConfig(model_config);
}

namespace {
NamedTensor Float32Tensor(const std::string& name,
                          std::vector<int64_t> shape,
                          const std::vector<float>& values) {
  NamedTensor tensor;
  tensor.name = name;
  tensor.dtype = DType::kF32;
  tensor.shape = std::move(shape);
  size_t count = 1;
  for (int64_t d : tensor.shape) count *= static_cast<size_t>(d);
  VGGT_SLAM_CHECK(
      count == values.size(),
      name << ": " << values.size() << " values for " << count << " elements");
  tensor.bytes.resize(values.size() * sizeof(float));
  if (!values.empty()) {
    std::memcpy(tensor.bytes.data(), values.data(), tensor.bytes.size());
  }
  return tensor;
}
}  // namespace

void WriteVggtPrediction(const fs::path& path,
                         const ImageBatch& images,
                         const VggtPrediction& p) {
  const int64_t s = p.num_frames, h = p.height, w = p.width;
  std::vector<NamedTensor> tensors;
  tensors.push_back(
      Float32Tensor("images",
                    {images.num_images, 3, images.height, images.width},
                    images.pixels));
  if (!p.pose_enc.empty()) {
    tensors.push_back(Float32Tensor("pose_enc", {s, 9}, p.pose_enc));
    tensors.push_back(Float32Tensor("extrinsic", {s, 3, 4}, p.extrinsic));
    tensors.push_back(Float32Tensor("intrinsic", {s, 3, 3}, p.intrinsic));
  }
  if (!p.depth.empty()) {
    tensors.push_back(Float32Tensor("depth", {s, h, w, 1}, p.depth));
    tensors.push_back(Float32Tensor("depth_conf", {s, h, w}, p.depth_conf));
  }
  if (!p.world_points.empty()) {
    tensors.push_back(
        Float32Tensor("world_points", {s, h, w, 3}, p.world_points));
    tensors.push_back(
        Float32Tensor("world_points_conf", {s, h, w}, p.world_points_conf));
  }
  WriteSafetensors(path, tensors);
}

}  // namespace vggt_slam
