// The interfaces the reconstruction pipeline drives its networks through
// (METHOD.md §3 and §5), so that the same pipeline runs VGGT, the simulator of
// the back-end tests, or a future model:
//  * SubmapPredictor: poses, intrinsics, depth and confidence of a submap
//    (regular or a 2-frame loop pair), and the loop-closure match score.
//  * DescriptorExtractor: one global descriptor per keyframe for retrieval
//    (SALAD in the paper; retrieval.h stores and searches them).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

// One keyframe handed to a predictor.
struct KeyframeImage {
  int keyframe_index = -1;     // index into the run's keyframe list
  int input_index = -1;        // index into the run's list of input images
  std::string image_name;      // path relative to --image_path
  std::filesystem::path path;  // the file it was decoded from
  double timestamp_s = 0.0;    // from the file name or rgb.txt
  ImageU8 image;               // decoded as stored (1 to 4 channels)
};

// Seconds a predictor spent, by stage (added to, never reset).
struct PredictorTiming {
  double preprocess_s = 0.0;  // decoding is not included: resizing, batching
  double network_s = 0.0;     // the network itself (or the simulator)
};

// A loop pair's 2-frame submap and its match score, from one network pass.
struct LoopPairPrediction {
  SubmapPrediction submap;  // as PredictSubmap(..., is_loop_closure = true)
  double alpha = 0.0;       // as MatchScore
};

class SubmapPredictor {
 public:
  virtual ~SubmapPredictor() = default;

  // One line for logs and report.json, e.g. "vggt-tiny-test, cpu, fp32".
  virtual std::string Describe() const = 0;

  // The prediction for `frames` (>= 1, in submap order: for a regular submap
  // after the first, frame 0 is the overlap frame; for a loop-closure pair
  // [query, retrieved]). The result has one FramePrediction per frame with
  // keyframe_index, image_name and timestamp_s copied from the input, frame 0
  // at cam_from_world = I, and submap_index / is_loop_closure as given.
  // Throws InputError naming the frame when the input cannot be predicted.
  virtual SubmapPrediction PredictSubmap(
      const std::vector<const KeyframeImage*>& frames,
      int submap_index,
      bool is_loop_closure,
      PredictorTiming* timing) = 0;

  // The loop-closure match score alpha of METHOD.md §5 for the pair
  // [query, retrieved] (higher: more likely the same place).
  virtual double MatchScore(const KeyframeImage& query,
                            const KeyframeImage& retrieved,
                            PredictorTiming* timing) = 0;

  // What verifying a loop needs (METHOD.md §5): the loop-closure submap of
  // [query, retrieved] with index `submap_index` and the pair's match score,
  // from one pass through the network, as the released VGGT-SLAM computes
  // the score inside the 2-frame prediction. Same results as PredictSubmap
  // and MatchScore; same errors.
  virtual LoopPairPrediction PredictLoopPair(const KeyframeImage& query,
                                             const KeyframeImage& retrieved,
                                             int submap_index,
                                             PredictorTiming* timing) = 0;
};

class DescriptorExtractor {
 public:
  virtual ~DescriptorExtractor() = default;

  virtual std::string Describe() const = 0;
  // Columns of the descriptor matrices.
  virtual int dimension() const = 0;
  // One row per frame, in order.
  virtual DescriptorMatrix Extract(
      const std::vector<const KeyframeImage*>& frames) = 0;
};

}  // namespace vggt_slam
