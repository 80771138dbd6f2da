// `vggt-slam query`: a reconstruction's keyframes ranked by the cosine
// similarity of their PE-Core embeddings (keyframe_embeddings.h) to a text's
// (METHOD.md §7, the retrieval half of open-set detection). Writes the
// ranking as JSON and a contact sheet PNG of the best keyframes; with a
// segmenter model, goes on to the 3-D half (detect.h) on the best ones.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/sam3.h"
#include "vggt_slam/pipeline/detect.h"
#include "vggt_slam/pipeline/keyframe_embeddings.h"

namespace vggt_slam {

struct QueryOptions {
  // A reconstruct output folder with OUT/semantic/keyframe_embeddings
  // .safetensors.
  std::filesystem::path input_path;
  std::string text;  // UTF-8, not empty
  int top_k = 5;     // keyframes listed and drawn (at most all of them)
  // The ranking JSON; empty: INPUT/semantic/query.json. The contact sheet
  // goes beside it with the extension .png.
  std::filesystem::path output_path;
  // PE-Core checkpoint and config; empty: those the embeddings were made
  // with (recorded in the embeddings file).
  std::filesystem::path semantic_model_path;
  std::filesystem::path semantic_model_config;
  ComputeDevice device = ComputeDevice::kAuto;
  int num_threads = 0;  // CPU threads for libtorch (0: its default)
  // Open-set detection, on when segmenter.model_path is given
  // (--segmenter_model_path, --segmenter_model_config, --segmenter_precision;
  // device and threads are the ones above): the best `detect_top_k` matches
  // are segmented with the text and each kept instance gets a 3-D box
  // (detect.h). Its outputs go beside the ranking JSON: detections.json
  // (NAME_detections.json for an --output_path NAME.json), .ply and .png.
  Sam3Options segmenter;
  int detect_top_k = 1;
  double merge_overlap = 0.5;             // --merge_overlap (DetectOptions)
  BoxMethod box = BoxMethod::kMinVolume;  // --box
  InstanceFilterOptions instances;        // --mask_threshold, --keep_threshold

  bool Check(std::string* why) const;
};

struct QueryMatch {
  int rank = 0;        // 1 = best
  float score = 0.0f;  // cosine similarity
  EmbeddedKeyframe keyframe;
};

struct QueryResult {
  std::string text;
  std::string model_id;
  std::vector<int64_t> tokens;      // the text's context_length token ids
  int num_keyframes = 0;            // ranked
  std::vector<QueryMatch> matches;  // the top_k, best first
  std::filesystem::path json_path;
  std::filesystem::path contact_sheet_path;
  double load_s = 0.0;           // the text tower
  double text_s = 0.0;           // tokenising and embedding the text
  double rank_s = 0.0;           // similarities and sorting
  double contact_sheet_s = 0.0;  // reading the top-k images, writing the PNG
  // With a segmenter: what it found (an empty list is "not found").
  std::optional<DetectResult> detection;
  double segmenter_load_s = 0.0;
};

// The indices of the `top_k` rows of `embeddings` with the largest dot
// product with `query`, best first (ties: the lower row first), and their
// scores. Both sides L2-normalised make the dot product the cosine.
std::vector<std::pair<int, float>> RankByCosine(
    const DescriptorMatrix& embeddings,
    const std::vector<float>& query,
    int top_k);

// Loads the embeddings and the text tower, ranks, writes the JSON and the
// contact sheet, then, with a segmenter, detects. Throws InputError (one
// line) for an empty text, a folder without embeddings, a text tower whose
// ModelId() differs from the embeddings' model, unwritable outputs, and as
// Sam3Detector and RunDetect do (bad segmenter files, a reconstruction
// without keyframe depth).
QueryResult RunQuery(const QueryOptions& options);

// The ranking JSON RunQuery writes.
std::string QueryResultJson(const QueryResult& result);

}  // namespace vggt_slam
