#include "vggt_slam/pipeline/keyframe_geometry.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kFormat = "vggt-slam-keyframes/1";

// Row-major numbers of a fixed-size matrix.
template <typename Matrix>
json Numbers(const Matrix& matrix) {
  json values = json::array();
  for (int r = 0; r < matrix.rows(); ++r) {
    for (int c = 0; c < matrix.cols(); ++c) values.push_back(matrix(r, c));
  }
  return values;
}

template <typename Matrix>
Matrix FromNumbers(const json& values) {
  Matrix matrix;
  if (!values.is_array() ||
      values.size() != static_cast<size_t>(matrix.size())) {
    throw std::invalid_argument("a matrix has the wrong number of entries");
  }
  for (int r = 0; r < matrix.rows(); ++r) {
    for (int c = 0; c < matrix.cols(); ++c) {
      matrix(r, c) = values.at(r * matrix.cols() + c).template get<double>();
    }
  }
  return matrix;
}

}  // namespace

fs::path KeyframeGeometryPath(const fs::path& output) {
  return output / "cache" / "keyframes.json";
}

void WriteKeyframeGeometry(const fs::path& path,
                           const std::vector<KeyframeGeometry>& keyframes) {
  json rows = json::array();
  for (const KeyframeGeometry& k : keyframes) {
    rows.push_back({{"keyframe_index", k.keyframe_index},
                    {"image_name", k.image_name},
                    {"image_path", k.image_path.string()},
                    {"submap", k.submap},
                    {"frame", k.frame},
                    {"original_width", k.original_width},
                    {"original_height", k.original_height},
                    {"world_from_node", Numbers(k.world_from_node)},
                    {"world_from_cam", Numbers(k.world_from_cam.matrix())},
                    {"intrinsics", Numbers(k.intrinsics)},
                    {"confidence_threshold", k.confidence_threshold}});
  }
  // nlohmann writes doubles with round-trip precision.
  const std::string text =
      json{{"format", kFormat}, {"keyframes", rows}}.dump(1) + "\n";
  CreateWritableDirectory(path.parent_path());
  WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
}

std::vector<KeyframeGeometry> ReadKeyframeGeometry(const fs::path& path) {
  if (!fs::is_regular_file(path)) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << " does not exist: the reconstruction has no "
                             "keyframe depth to lift (its cache/ is missing "
                             "or it was made by an older vggt-slam); run "
                             "reconstruct again");
  }
  const json file = json::parse(ReadTextFile(path), nullptr, false);
  if (file.is_discarded() || !file.is_object() ||
      file.value("format", "") != kFormat) {
    VGGT_SLAM_THROW_INPUT(path.string() << " is not a " << kFormat
                                        << " file; run reconstruct again");
  }
  std::vector<KeyframeGeometry> keyframes;
  try {
    for (const json& row : file.at("keyframes")) {
      KeyframeGeometry k;
      k.keyframe_index = row.at("keyframe_index").get<int>();
      k.image_name = row.at("image_name").get<std::string>();
      k.image_path = row.at("image_path").get<std::string>();
      k.submap = row.at("submap").get<int>();
      k.frame = row.at("frame").get<int>();
      k.original_width = row.at("original_width").get<int>();
      k.original_height = row.at("original_height").get<int>();
      k.world_from_node =
          FromNumbers<Eigen::Matrix4d>(row.at("world_from_node"));
      k.world_from_cam.matrix() =
          FromNumbers<Eigen::Matrix4d>(row.at("world_from_cam"));
      k.intrinsics = FromNumbers<Eigen::Matrix3d>(row.at("intrinsics"));
      k.confidence_threshold = row.at("confidence_threshold").get<float>();
      keyframes.push_back(std::move(k));
    }
  } catch (const std::exception& error) {
    VGGT_SLAM_THROW_INPUT(path.string() << " is malformed (" << error.what()
                                        << "); run reconstruct again");
  }
  return keyframes;
}

}  // namespace vggt_slam
