#include "vggt_slam/pipeline/keyframe_embeddings.h"

#include <nlohmann/json.hpp>

#include "float_matrix_tensor.h"
#include "keyframe_store.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kFormat = "vggt-slam-keyframe-embeddings/1";
constexpr const char* kTensor = "embeddings";
constexpr const char* kMetadata = "semantic";

PeCoreOptions VisionOnly(PeCoreOptions options) {
  options.towers = PeCoreTowers::kVision;
  return options;
}

}  // namespace

KeyframeEmbedder::KeyframeEmbedder(PeCoreOptions options)
    : encoder_(
          std::make_unique<PeCoreEncoder>(VisionOnly(std::move(options)))) {}

KeyframeEmbedder::~KeyframeEmbedder() = default;

DescriptorMatrix KeyframeEmbedder::Embed(
    const std::vector<const KeyframeImage*>& frames) const {
  DescriptorMatrix rows(frames.size(), dimension());
  if (frames.empty()) return rows;
  std::vector<ImageU8> images;
  images.reserve(frames.size());
  for (const KeyframeImage* frame : frames) {
    images.push_back(DecodedPixels(frame));
  }
  const PeCoreEmbeddings embeddings = encoder_->EmbedImages(images);
  for (size_t i = 0; i < embeddings.size(); ++i) {
    rows.row(i) = Eigen::Map<const Eigen::RowVectorXf>(embeddings[i].data(),
                                                       embeddings[i].size());
  }
  return rows;
}

const std::string& KeyframeEmbedder::ModelId() const {
  return encoder_->ModelId();
}

const std::string& KeyframeEmbedder::ConfigName() const {
  return encoder_->config().name;
}

int KeyframeEmbedder::dimension() const { return encoder_->EmbeddingDim(); }

std::string KeyframeEmbedder::Describe() const {
  return "PE-Core " + encoder_->Summary();
}

fs::path KeyframeEmbeddingsPath(const fs::path& output) {
  return output / "semantic" / "keyframe_embeddings.safetensors";
}

void WriteKeyframeEmbeddings(const fs::path& path,
                             const KeyframeEmbeddings& embeddings) {
  VGGT_SLAM_CHECK(static_cast<size_t>(embeddings.embeddings.rows()) ==
                      embeddings.keyframes.size(),
                  "one embedding per keyframe expected");
  json keyframes = json::array();
  for (const EmbeddedKeyframe& keyframe : embeddings.keyframes) {
    keyframes.push_back({{"keyframe_index", keyframe.keyframe_index},
                         {"image_name", keyframe.image_name},
                         {"image_path", keyframe.image_path.string()},
                         {"submap", keyframe.submap},
                         {"frame", keyframe.frame}});
  }
  const json meta = {{"format", kFormat},
                     {"model_id", embeddings.model_id},
                     {"config_name", embeddings.config_name},
                     {"model_path", embeddings.model_path.string()},
                     {"model_config", embeddings.model_config.string()},
                     {"keyframes", keyframes}};
  CreateWritableDirectory(path.parent_path());
  WriteSafetensors(path,
                   {FloatMatrixTensor(kTensor, embeddings.embeddings)},
                   {{kMetadata, meta.dump()}});
}

KeyframeEmbeddings ReadKeyframeEmbeddings(const fs::path& path) {
  if (!fs::is_regular_file(path)) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << " does not exist: the reconstruction has no "
                             "keyframe embeddings (run reconstruct with "
                             "--semantic_model_path)");
  }
  const std::shared_ptr<const SafetensorsFile> file =
      SafetensorsFile::Open(path);
  const auto bad = [&](const std::string& what) {
    VGGT_SLAM_THROW_INPUT(
        path.string() << " is not a keyframe embeddings file (" << what << ")");
  };
  const auto found = file->metadata().find(kMetadata);
  if (found == file->metadata().end()) bad("no metadata");
  const json meta = json::parse(found->second, nullptr, false);
  if (meta.is_discarded() || !meta.is_object() ||
      meta.value("format", "") != kFormat) {
    bad("format is not " + std::string(kFormat));
  }
  KeyframeEmbeddings embeddings;
  try {
    embeddings.model_id = meta.at("model_id").get<std::string>();
    embeddings.config_name = meta.at("config_name").get<std::string>();
    embeddings.model_path = meta.at("model_path").get<std::string>();
    embeddings.model_config = meta.at("model_config").get<std::string>();
    for (const json& row : meta.at("keyframes")) {
      EmbeddedKeyframe keyframe;
      keyframe.keyframe_index = row.at("keyframe_index").get<int>();
      keyframe.image_name = row.at("image_name").get<std::string>();
      keyframe.image_path = row.at("image_path").get<std::string>();
      keyframe.submap = row.at("submap").get<int>();
      keyframe.frame = row.at("frame").get<int>();
      embeddings.keyframes.push_back(std::move(keyframe));
    }
  } catch (const json::exception& error) {
    bad(error.what());
  }
  if (!file->Contains(kTensor)) bad("no tensor " + std::string(kTensor));
  const TensorView& view = file->Get(kTensor);
  if (view.dtype != DType::kF32 || view.shape.size() != 2 ||
      view.shape[0] != static_cast<int64_t>(embeddings.keyframes.size())) {
    bad("embeddings are not F32 with one row per keyframe");
  }
  embeddings.embeddings = FloatMatrixFromView(view);
  return embeddings;
}

}  // namespace vggt_slam
