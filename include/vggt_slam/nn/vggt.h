// Running VGGT (facebook/VGGT-1B or any config of vggt_config.h) on a set of
// preprocessed frames: camera poses and intrinsics, depth with confidence,
// optionally the point map, and the loop-closure match score from the
// global attention (METHOD.md §3, §5). No libtorch types cross this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/nn/match_score.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/nn/vggt_config.h"

namespace vggt_slam {

// Precision of the camera and DPT heads.
enum class HeadPrecision {
  // On the CPU the compute precision where this libtorch has its CPU
  // convolutions (2.x: bf16 ConvTranspose2d; 1.13: fp32); on CUDA fp32, as
  // the reference (VGGT.forward disables CUDA autocast for the heads).
  kAuto,
  kFp32,     // always float32
  kCompute,  // always the compute precision (fp32 where it is unsupported)
};
// "auto" | "fp32" | "compute"; InputError naming the valid values otherwise.
HeadPrecision ParseHeadPrecision(const std::string& name);
const char* HeadPrecisionName(HeadPrecision precision);

struct VggtOptions {
  // safetensors checkpoint; empty = the config's weights file in the default
  // weights folder (DefaultWeightsDir()).
  std::filesystem::path model_path;
  // Model config JSON; empty = the built-in VGGT-1B (models/configs/vggt-1b).
  std::filesystem::path model_config;
  ComputeDevice device = ComputeDevice::kAuto;  // auto: CUDA if available
  Precision precision = Precision::kAuto;       // see ResolvePrecision
  bool depth_head = true;                       // run the depth head
  bool point_head = false;                      // run the point head
  int dpt_frames_per_chunk = 8;  // frames per DPT pass (<= 0: all at once)
  HeadPrecision heads_precision = HeadPrecision::kAuto;
  int num_threads = 0;  // CPU threads for libtorch (0 = its default)

  bool Check(std::string* why) const;
};

// Per-frame outputs, batch dimension removed, row-major float32.
struct VggtPrediction {
  int num_frames = 0;
  int height = 0;
  int width = 0;
  std::vector<float> pose_enc;      // (S, 9): t, quaternion xyzw, fov_h, fov_w
  std::vector<float> extrinsic;     // (S, 3, 4) cam_from_world [R | t], OpenCV
  std::vector<float> intrinsic;     // (S, 3, 3) in pixels of the input grid
  std::vector<float> depth;         // (S, H, W) (the reference's trailing 1)
  std::vector<float> depth_conf;    // (S, H, W)
  std::vector<float> world_points;  // (S, H, W, 3), point head only
  std::vector<float> world_points_conf;  // (S, H, W), point head only
};

// What a checkpoint holds, by top-level module.
struct CheckpointSummary {
  struct Module {
    std::string name;        // "aggregator", "camera_head", ...
    int64_t num_parameters;  // elements
    int64_t num_tensors;
    bool used;  // false for ignored prefixes (track_head)
  };
  std::vector<Module> modules;
  int64_t total_parameters = 0;
  int64_t used_parameters = 0;
  std::string dtypes;  // e.g. "F32"
};

class VggtPredictor {
 public:
  // Loads the config and the checkpoint (validated key by key, zero-copy
  // where the dtype matches). Throws InputError for a bad config, a missing
  // or mismatching checkpoint, or an unavailable device. Also tunes glibc's
  // malloc for large tensors, once per process (see torch_compat.h).
  explicit VggtPredictor(const VggtOptions& options);
  ~VggtPredictor();

  // Runs the network on frames (S >= 1) whose height and width are
  // multiples of the patch size. Frame 0 is the reference frame.
  VggtPrediction Predict(const ImageBatch& frames) const;

  // The q/k of global block `layer` for a 2-frame input (query frame first,
  // as in METHOD.md §5) and their match score. Runs the aggregator only up
  // to that block. Throws InputError unless there are 2 frames and `layer`
  // is a global block of the model.
  struct MatchResult {
    AttentionQk qk;
    MatchScore score;
  };
  MatchResult Match(const ImageBatch& pair,
                    int layer = kDefaultMatchLayer,
                    const MatchScoreOptions& options = {}) const;

  // Predict and Match of a 2-frame loop pair [query, retrieved] from one
  // forward pass, as the released VGGT-SLAM verifies a loop (METHOD.md §5):
  // the q/k of global block `layer` are captured on the way through the
  // aggregator. Same outputs as Predict(pair) and Match(pair, layer,
  // options); same errors as Match.
  struct PairResult {
    VggtPrediction prediction;
    MatchResult match;
  };
  PairResult PredictPair(const ImageBatch& pair,
                         int layer = kDefaultMatchLayer,
                         const MatchScoreOptions& options = {}) const;

  // Forward passes started by Predict, Match and PredictPair so far (one
  // each), for tests and timing reports.
  int64_t num_forward_passes() const;

  const VggtConfig& config() const;
  ComputeDevice device() const;  // resolved (never kAuto)
  Precision precision() const;   // resolved (never kAuto)
  // Whether the heads run in precision() (else in fp32), resolved.
  bool heads_in_compute_precision() const;
  const std::filesystem::path& weights_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// $VGGT_SLAM_HOME if set, else ~/.cache/vggt-slam.
std::filesystem::path DefaultWeightsDir();

// `explicit_path` if given (must exist), else the config's weights file in
// DefaultWeightsDir(). When it is missing the InputError says which file to
// place where and how to download it (models/download_vggt.sh).
std::filesystem::path ResolveVggtWeights(
    const std::filesystem::path& explicit_path, const VggtConfig& config);

// Loads `options.model_config` (or the built-in VGGT-1B config).
VggtConfig LoadVggtConfigOrDefault(const std::filesystem::path& model_config);

// Validates `checkpoint` against `config` (every key, shape, dtype; nothing
// unexpected) without loading it, and counts its parameters per module.
CheckpointSummary InspectVggtCheckpoint(
    const VggtConfig& config, const std::filesystem::path& checkpoint);

// Writes the images and predictions as a safetensors file (float32, batch
// dimension removed): images (S,3,H,W), pose_enc (S,9), extrinsic (S,3,4),
// intrinsic (S,3,3), depth (S,H,W,1), depth_conf (S,H,W), and world_points
// (S,H,W,3) / world_points_conf (S,H,W) when present.
void WriteVggtPrediction(const std::filesystem::path& path,
                         const ImageBatch& images,
                         const VggtPrediction& prediction);

}  // namespace vggt_slam
