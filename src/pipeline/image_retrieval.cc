#include "vggt_slam/pipeline/image_retrieval.h"

#include <cstring>
#include <nlohmann/json.hpp>
#include <ostream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {

bool ImageRetrievalOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      !image_path.empty(), image_path, "an image folder (not empty)");
  VGGT_SLAM_CHECK_OPTION(top_k >= 1, top_k, ">= 1");
  VGGT_SLAM_CHECK_NESTED_OPTIONS(salad);
  return true;
}

std::vector<std::vector<ImageMatch>> FindImageNeighbors(
    const DescriptorMatrix& descriptors, int top_k) {
  if (top_k < 1) VGGT_SLAM_THROW_INPUT("--top_k " << top_k << " must be >= 1");
  const int count = static_cast<int>(descriptors.rows());
  std::vector<std::vector<ImageMatch>> matches(count);
  if (count == 0) return matches;
  DescriptorDatabase database(static_cast<int>(descriptors.cols()));
  for (int i = 0; i < count; ++i) {
    database.AddSubmap(i, descriptors.row(i));
  }
  for (int i = 0; i < count; ++i) {
    for (const LoopCandidate& found :
         database.Nearest(descriptors.row(i), top_k, {i})) {
      matches[i].push_back({found.submap_index, found.distance});
    }
  }
  return matches;
}

std::string ImageNeighborsToJson(const ImageNeighbors& neighbors) {
  nlohmann::json list = nlohmann::json::array();
  for (size_t i = 0; i < neighbors.matches.size(); ++i) {
    nlohmann::json matches = nlohmann::json::array();
    for (const ImageMatch& match : neighbors.matches[i]) {
      matches.push_back({{"image", neighbors.images.at(match.image)},
                         {"distance", match.distance}});
    }
    list.push_back(
        {{"query", neighbors.images.at(i)}, {"matches", std::move(matches)}});
  }
  const nlohmann::json json{{"images", neighbors.images},
                            {"neighbors", std::move(list)}};
  return json.dump(2) + "\n";
}

namespace {

void WriteDescriptors(const std::filesystem::path& path,
                      const ImageNeighbors& neighbors,
                      const DescriptorMatrix& descriptors,
                      const std::string& model) {
  NamedTensor tensor;
  tensor.name = "descriptors";
  tensor.dtype = DType::kF32;
  tensor.shape = {descriptors.rows(), descriptors.cols()};
  tensor.bytes.resize(descriptors.size() * sizeof(float));
  if (descriptors.size() > 0) {
    std::memcpy(tensor.bytes.data(), descriptors.data(), tensor.bytes.size());
  }
  WriteSafetensors(
      path,
      {tensor},
      {{"images", nlohmann::json(neighbors.images).dump()}, {"model", model}});
}

}  // namespace

ImageNeighbors RetrieveImages(const ImageRetrievalOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("retrieve: " << why);
  const std::vector<std::filesystem::path> files =
      ListImageFiles(options.image_path);
  ImageNeighbors neighbors;
  std::vector<ImageU8> images;
  for (const std::filesystem::path& file : files) {
    neighbors.images.push_back(file.filename().string());
    images.push_back(ReadImage(file));
  }
  const SaladPredictor predictor(options.salad);
  LogInfo("describing " + std::to_string(images.size()) + " images with " +
          predictor.Summary());
  const SaladDescriptors rows = predictor.Describe(images);
  DescriptorMatrix descriptors(rows.size(), predictor.dimension());
  for (size_t i = 0; i < rows.size(); ++i) {
    descriptors.row(i) =
        Eigen::Map<const Eigen::RowVectorXf>(rows[i].data(), rows[i].size());
  }
  neighbors.matches = FindImageNeighbors(descriptors, options.top_k);
  if (!options.descriptors_path.empty()) {
    WriteDescriptors(
        options.descriptors_path, neighbors, descriptors, predictor.Summary());
  }
  if (!options.output_path.empty()) {
    const std::string json = ImageNeighborsToJson(neighbors);
    WriteFileAtomically(options.output_path,
                        [&](std::ostream& out) { out << json; });
  }
  return neighbors;
}

}  // namespace vggt_slam
