// The per-submap cache of `vggt-slam reconstruct` (OUT/cache/, see
// docs/pipeline.md): everything the back end and the exports need from one
// regular submap, written atomically as soon as the submap (with its loop
// closures) is done, so that a run can resume after a crash and give the
// same result.
//
// Two safetensors files per submap. submap_NNNNNN.safetensors (the
// prediction stage) holds
//   frames.F.depth / frames.F.confidence   F16 (H, W)
//   frames.F.cam_from_world                F64 (4, 4)
//   frames.F.intrinsics                    F64 (3, 3)
//   descriptors                            F32 (frames, dim), when retrieval
//   semantic_embeddings                    F32 (new frames, dim), with
//                                          --semantic_model_path
// and loops_NNNNNN.safetensors (the verification stage) holds
//   pairs.J.frames.F.*                     the loop pairs to add, as above
// with the rest (names, stamps, loop attempts, timings) as JSON in the
// metadata entry "record" of each. The two are written by different stages
// of a staged run (reconstruct.h), so no two tasks ever write one file; the
// graph's verdict on a loop is not cached but recomputed when the submaps are
// added to the graph, which is cheap and deterministic.
//
// Depth and confidence are stored as IEEE half floats: a relative rounding
// error below 2^-11 (0.05 %), far below VGGT's depth error (a few percent),
// for half the bytes of float32. The pipeline rounds every prediction with
// ReduceForCache before using it, so a resumed run sees bit for bit what the
// uninterrupted run saw.
#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/pipeline/model_files.h"

namespace vggt_slam {

// The largest finite IEEE half float; larger values are clamped to it.
constexpr float kMaxHalfFloat = 65504.0f;

// Rounds depth and confidence to the nearest half float (clamping to
// +-kMaxHalfFloat) and drops the colours (the exports take them from the
// image files). Non-finite values must have been removed before.
void ReduceForCache(SubmapPrediction* submap);

// What the pipeline knows about a frame beyond its prediction.
struct CachedFrameInfo {
  int input_index = -1;    // position in the run's input image list
  int original_width = 0;  // size of the image file, pixels
  int original_height = 0;
};

// One loop-closure candidate of a submap and what became of it (METHOD.md
// §5).
struct LoopAttempt {
  int query_submap = -1;  // this submap
  int query_frame = -1;   // frame of this submap
  int query_keyframe = -1;
  std::string query_image;
  int retrieved_submap = -1;
  int retrieved_frame = -1;
  int retrieved_keyframe = -1;
  std::string retrieved_image;
  double distance = 0.0;  // descriptor L2 distance
  double alpha = 0.0;     // match score
  bool accepted = false;  // alpha >= match_threshold and the back end took it
  // "accepted", or why not (alpha below the threshold, back-end refusal);
  // "" in the cache for a pair that verification passed to the graph.
  std::string outcome;
  // The loop-closure submap: its 2-frame prediction's index, set when
  // verification passes the pair to the graph (-1 after a refusal).
  int loop_submap_index = -1;
};

struct SubmapRecord {
  SubmapPrediction prediction;              // reduced, with ReduceForCache
  std::vector<CachedFrameInfo> frame_info;  // one per prediction frame
  DescriptorMatrix descriptors;  // one row per frame; 0 rows without retrieval
  // PE-Core embeddings of the submap's new keyframes (all frames but the
  // overlap frame; every frame of submap 0); 0 rows when off.
  DescriptorMatrix semantic_embeddings;
  // Fallbacks taken on odd predictions (see docs/pipeline.md), one line each.
  std::vector<std::string> fallbacks;
  // Seconds spent computing this record in the run that wrote it.
  double preprocess_s = 0.0;
  double network_s = 0.0;
  double retrieval_s = 0.0;
  double semantic_s = 0.0;
};

// The verified loop candidates of one regular submap (METHOD.md §5), before
// the graph has seen them.
struct LoopRecord {
  int submap_index = -1;
  // Every candidate in retrieval order; those with an empty outcome go to
  // the graph, in this order.
  std::vector<LoopAttempt> attempts;
  // The 2-frame predictions of those, finalised, in the order of `attempts`.
  std::vector<SubmapPrediction> pairs;
  std::vector<std::string> fallbacks;  // of the pairs' predictions
  double verification_s = 0.0;
};

// cache_dir/submap_NNNNNN.safetensors
std::filesystem::path SubmapCachePath(const std::filesystem::path& cache_dir,
                                      int submap_index);

// Writes atomically (temporary name, then rename). Throws InputError when the
// folder is not writable.
void WriteSubmapRecord(const std::filesystem::path& path,
                       const SubmapRecord& record);

// Throws InputError naming the file when it is missing or malformed.
SubmapRecord ReadSubmapRecord(const std::filesystem::path& path);

// Frame `frame` of the regular prediction of a cached submap, read alone.
FramePrediction ReadCachedFrame(const std::filesystem::path& path, int frame);

// The retrieval descriptors of a cached submap, read alone (0 rows when the
// run has no retrieval).
DescriptorMatrix ReadCachedDescriptors(const std::filesystem::path& path);

// cache_dir/loops_NNNNNN.safetensors
std::filesystem::path LoopCachePath(const std::filesystem::path& cache_dir,
                                    int submap_index);
void WriteLoopRecord(const std::filesystem::path& path,
                     const LoopRecord& record);
LoopRecord ReadLoopRecord(const std::filesystem::path& path);

// --- The run manifest, OUT/cache/run.json ----------------------------------
// It holds the fingerprint of the run that made the cache: every option that
// changes a cached submap (options_json.h, less the input and output folders,
// the exports, resume and the thread count), the names of the input images,
// the model files by content, and the predictor and retrieval as resolved. A
// run resumes only from a cache with the same fingerprint.

struct ReconstructOptions;

// `semantic` is the embedding model's ModelId(), "" when off.
nlohmann::json RunFingerprint(const ReconstructOptions& options,
                              const std::vector<std::string>& image_names,
                              const std::vector<ModelFile>& model_files,
                              const std::string& predictor,
                              const std::string& retrieval,
                              const std::string& semantic);

// Starts a cache: writes run.json with the fingerprint atomically.
void WriteRunManifest(const std::filesystem::path& cache_dir,
                      const nlohmann::json& fingerprint);

bool HasRunManifest(const std::filesystem::path& cache_dir);

// Throws InputError "cannot resume the run in OUTPUT: KEY (cached run: A,
// now: B) differs; ..." naming the first differing setting, or saying the
// manifest is unreadable or from another version.
void CheckRunManifest(const std::filesystem::path& cache_dir,
                      const nlohmann::json& fingerprint,
                      const std::filesystem::path& output);

// The number of consecutive submaps from submap 0 on with both files.
int CountCachedSubmaps(const std::filesystem::path& cache_dir);

}  // namespace vggt_slam
