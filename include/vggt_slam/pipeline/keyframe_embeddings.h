// CLIP embeddings of a reconstruction's keyframes for open-set queries
// (METHOD.md §7): the PE-Core vision tower (nn/pe_core.h) behind the
// pipeline's keyframes, and the file `reconstruct --semantic_model_path`
// writes and `vggt-slam query` reads, OUT/semantic/keyframe_embeddings
// .safetensors (docs/outputs.md):
//   embeddings   F32 (keyframes, dim), L2-normalised, row = keyframe index
// and as JSON in the metadata entry "semantic": the format, the model id and
// files, and per row the image name and path, submap and frame.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/nn/pe_core.h"

namespace vggt_slam {

// The PE-Core vision tower on keyframes. Loads only that tower; batches of
// PeCoreOptions::batch_size images per network pass.
class KeyframeEmbedder {
 public:
  // Throws InputError (one line naming the file) for a bad checkpoint or
  // config, or an unavailable device.
  explicit KeyframeEmbedder(PeCoreOptions options);
  ~KeyframeEmbedder();

  // One L2-normalised row per frame, in order. Throws InputError for a frame
  // without a decoded image.
  DescriptorMatrix Embed(const std::vector<const KeyframeImage*>& frames) const;

  // PeCoreEncoder::ModelId(): the same for the text tower of these weights.
  const std::string& ModelId() const;
  const std::string& ConfigName() const;
  int dimension() const;
  // e.g. "PE-Core pe-core-l14-336, cpu, fp32".
  std::string Describe() const;

 private:
  std::unique_ptr<PeCoreEncoder> encoder_;
};

// Where one row of the embeddings came from.
struct EmbeddedKeyframe {
  int keyframe_index = -1;
  std::string image_name;            // relative to the run's --image_path
  std::filesystem::path image_path;  // absolute
  int submap = -1;                   // the regular submap that added it
  int frame = -1;                    // its frame in that submap
};

struct KeyframeEmbeddings {
  std::string model_id;     // KeyframeEmbedder::ModelId()
  std::string config_name;  // e.g. "pe-core-l14-336"
  // The checkpoint and config (absolute; empty config: the built-in one),
  // the defaults of `vggt-slam query`.
  std::filesystem::path model_path;
  std::filesystem::path model_config;
  std::vector<EmbeddedKeyframe> keyframes;  // one per row
  DescriptorMatrix embeddings;
};

// OUTPUT/semantic/keyframe_embeddings.safetensors
std::filesystem::path KeyframeEmbeddingsPath(
    const std::filesystem::path& output);

// Writes atomically (the folder is created). Deterministic: the same content
// gives the same bytes.
void WriteKeyframeEmbeddings(const std::filesystem::path& path,
                             const KeyframeEmbeddings& embeddings);

// Throws InputError naming the file when it is missing, not an embeddings
// file of this format, or inconsistent.
KeyframeEmbeddings ReadKeyframeEmbeddings(const std::filesystem::path& path);

}  // namespace vggt_slam
