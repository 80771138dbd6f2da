// The submap simulator: from a ground-truth sequence (sequence.h), what VGGT
// would return for every submap and every loop-closure pair, with the error
// model of noise.h. Deterministic for a given seed: every submap and every
// frame draws from its own random stream, so any prediction can be rebuilt
// alone (MakeFrame) and equals the one inside MakeSubmap.
//
// Keyframes follow METHOD.md §2 (optical-flow disparity) when the sequence
// has images and a motion threshold otherwise. Submaps follow §3 as the
// authors' code builds them: every submap has submap_size + 1 frames; submap
// k + 1 starts with the last keyframe of submap k (the overlap frame); the
// last one may be shorter. Loop-closure pairs are ground-truth revisits
// (they stand in for SALAD retrieval plus the attention match score of §5).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vggt_slam/frontend/keyframes.h"
#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/sim/noise.h"
#include "vggt_slam/sim/sequence.h"

namespace vggt_slam {

enum class KeyframeRule {
  kAuto,       // disparity when the sequence has images, motion otherwise
  kDisparity,  // METHOD.md §2 on the real images
  kMotion,     // ground-truth motion since the last keyframe
  kAll,        // every frame
};
const char* KeyframeRuleName(KeyframeRule rule);
// Inverse of KeyframeRuleName; throws InputError listing the valid names.
KeyframeRule ParseKeyframeRule(const std::string& name);

// The motion rule: a frame becomes a keyframe when it has moved or turned
// this much relative to the last keyframe. The defaults approximate the 50 px
// disparity rule for a 640 px wide camera (f = 525 px) at ~1.5 m: 50 / 525
// rad = 5.5 deg, or 50 / 525 * 1.5 m = 0.14 m.
struct MotionKeyframeOptions {
  double min_translation_m = 0.14;
  double min_rotation_deg = 5.5;

  bool Check(std::string* why) const;
};

// Ground-truth loop search (a stand-in for retrieval and verification).
struct LoopSearchOptions {
  // Loops kept per regular submap, best overlap first (METHOD.md max_loops).
  int max_loops_per_submap = 1;
  // A revisit needs camera centres at most this far apart, metres.
  double max_distance_m = 1.0;
  // ... optical axes at most this far apart, degrees.
  double max_angle_deg = 30.0;
  // ... and at least this fraction of each frame's scene points (true depth,
  // on a coarse pixel grid) inside the other frame's view.
  double min_view_overlap = 0.6;
  // Pixel stride of that coarse grid.
  int overlap_stride_px = 16;

  bool Check(std::string* why) const;
};

struct SubmapSimulatorOptions {
  // New keyframes per submap (METHOD.md §3; the TUM table uses 32).
  int submap_size = 16;
  KeyframeRule keyframe_rule = KeyframeRule::kAuto;
  MotionKeyframeOptions motion;
  KeyframeSelectorOptions disparity;
  LoopSearchOptions loops;
  SimNoiseOptions noise = SimNoiseOptions::None();
  // Seed of every random stream of the noise.
  uint64_t seed = 0;
  // Fill FramePrediction::rgb from the images (when the sequence has them).
  bool with_rgb = false;

  bool Check(std::string* why) const;
};

// A loop-closure pair: a keyframe of submap `query_submap` revisits the place
// of a keyframe of an earlier submap (never the immediately previous one).
struct SimLoop {
  int query_submap = -1;
  int query_frame = -1;       // index within the query submap
  int query_keyframe = -1;    // index into keyframes()
  int retrieved_submap = -1;  // the earliest submap holding the frame
  int retrieved_frame = -1;
  int retrieved_keyframe = -1;
  double distance_m = 0.0;    // between the camera centres
  double angle_deg = 0.0;     // between the optical axes
  double view_overlap = 0.0;  // the smaller of the two directions
};

// What the simulator put into one prediction (for tests and reports).
struct SimSubmapTruth {
  double metres_per_unit = 1.0;  // the submap's scale
  double focal_factor_x = 1.0;   // a_x of noise.h
  double focal_factor_y = 1.0;   // a_y
};

class SubmapSimulator {
 public:
  // Selects keyframes, builds the submaps and finds the loops. Throws
  // InputError when the options are bad, a file cannot be read, or there are
  // fewer than two keyframes.
  SubmapSimulator(const SimSequence& sequence,
                  const SubmapSimulatorOptions& options);

  const SimSequence& sequence() const { return sequence_; }
  const SubmapSimulatorOptions& options() const { return options_; }
  // Frame indices (into the sequence) of the keyframes, in order.
  const std::vector<int>& keyframes() const { return keyframes_; }
  // Keyframe indices of every regular submap's frames.
  const std::vector<std::vector<int>>& submaps() const { return submaps_; }
  int num_submaps() const { return static_cast<int>(submaps_.size()); }
  // All loops, by query submap.
  const std::vector<SimLoop>& loops() const { return loops_; }
  // Indices into loops() of the loops of regular submap k.
  std::vector<int> LoopsOfSubmap(int submap) const;

  // The prediction for regular submap k (submap_index = k).
  SubmapPrediction MakeSubmap(int submap) const;
  // Frame `frame` of MakeSubmap(submap), built alone (same values).
  FramePrediction MakeFrame(int submap, int frame) const;
  // The 2-frame loop-closure prediction [query, retrieved] of loops()[loop],
  // with submap_index = num_submaps() + loop and is_loop_closure set.
  SubmapPrediction MakeLoopSubmap(int loop) const;
  // The prediction for any list of sequence frames, for callers that choose
  // keyframes and submaps themselves (the reconstruct pipeline's simulated
  // predictor): frame f is sequence frame sequence_frames[f] with
  // keyframe_index keyframe_indices[f]; submap_index = stream_index. It draws
  // from random stream `stream_index` of a kind of its own, so it never
  // repeats the noise of MakeSubmap or MakeLoopSubmap.
  SubmapPrediction MakeExternalSubmap(const std::vector<int>& sequence_frames,
                                      const std::vector<int>& keyframe_indices,
                                      int stream_index) const;
  // The loop search's view overlap of two sequence frames (LoopSearchOptions::
  // min_view_overlap): the smaller of the fractions of each frame's scene
  // points that the other frame sees.
  double ViewOverlapOfFrames(int frame_a, int frame_b) const;

  SimSubmapTruth Truth(int submap) const;
  SimSubmapTruth LoopTruth(int loop) const;

 private:
  // Per-submap draws shared by its frames.
  struct SubmapDraw {
    double metres_per_unit = 1.0;
    Eigen::Vector2d focal_factor = Eigen::Vector2d::Ones();
    std::vector<Rigid3d> drift;  // D_j, left factor of cam_from_world
  };
  // What one prediction is made of: its random stream (kind << 32 | index),
  // its sequence frames and their keyframe indices.
  struct Plan {
    uint64_t stream = 0;
    std::vector<int> frames;
    std::vector<int> keyframes;
  };
  Plan RegularPlan(int submap) const;
  Plan LoopPlan(int loop) const;
  SubmapDraw DrawSubmap(uint64_t stream,
                        const std::vector<int>& frames,
                        const ImageF& first_true_depth) const;
  FramePrediction BuildFrame(uint64_t stream,
                             const std::vector<int>& frames,
                             const SubmapDraw& draw,
                             int frame,
                             const ImageF& true_depth) const;
  // All frames of `plan`, or only frame `only_frame` when >= 0.
  std::vector<FramePrediction> BuildFrames(const Plan& plan,
                                           int only_frame) const;
  SimSubmapTruth TruthOf(const Plan& plan) const;
  void SelectKeyframes();
  void FindLoops();

  const SimSequence& sequence_;
  SubmapSimulatorOptions options_;
  std::vector<int> keyframes_;
  std::vector<std::vector<int>> submaps_;
  std::vector<SimLoop> loops_;
};

}  // namespace vggt_slam
