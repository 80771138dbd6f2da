// Inter-edge measurements: how two copies of one keyframe, predicted by two
// different submaps, relate (METHOD.md §4 and §8).
//
// Every method returns Z = H_previous^-1 H_current in SL(4), i.e. the map of
// homogeneous points of the current copy's camera onto the previous copy's
// camera: X_previous ~ Z [X_current; 1]. An edge previous -> current with
// measurement Z then makes both copies put the overlap points at the same
// world position: X_w = H_previous X_previous = H_current X_current.
// "previous" is the copy whose submap came first (for the edges of a
// loop-closure submap: the query node for its frame 0, LC frame 1 for the
// retrieved node); its confidence alone decides the scale fallback.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "vggt_slam/frontend/submap.h"

namespace vggt_slam {

enum class AlignmentMethod {
  kCalibScale,  // VGGT-SLAM 2.0 (§4): [s K_p^-1 K_c 0; 0 1], default
  kSim3,        // Umeyama similarity on confident overlap points (§8)
  kSl4Points,   // 15-DoF homography from overlap points (§8, VGGT-SLAM 1.0)
};

// "calib-scale", "sim3", "sl4-points".
const char* AlignmentMethodName(AlignmentMethod method);
// Inverse of AlignmentMethodName; throws InputError naming `option`.
AlignmentMethod ParseAlignmentMethod(const std::string& name,
                                     const std::string& option);

// Which pixels an overlap estimate used (METHOD.md §4 fallbacks, in order).
enum class OverlapPixels {
  kConfidentInBoth,      // C > threshold in both copies
  kConfidentInPrevious,  // fewer than min_confident_pixels in both
  kPositiveConfidence,   // fewer than that in the previous copy too: C > 0
};
const char* OverlapPixelsName(OverlapPixels pixels);

// What to do when sl4-points finds the overlap points (nearly) planar: a 3-D
// homography is then not determined (a 4-dimensional family fits).
enum class DegeneratePolicy {
  kError,        // throw InputError saying "degenerate" (default)
  kUseEstimate,  // keep the least-squares estimate, as VGGT-SLAM 1.0 would,
                 // and flag the edge; it still throws when det <= 0
};
// "error", "use-estimate".
const char* DegeneratePolicyName(DegeneratePolicy policy);
// Inverse of DegeneratePolicyName; throws InputError listing the valid names.
DegeneratePolicy ParseDegeneratePolicy(const std::string& name);

struct AlignmentOptions {
  // Inter-edge measurement method.
  AlignmentMethod method = AlignmentMethod::kCalibScale;
  // Pixels needed before a fallback pixel set is used (METHOD.md §4).
  int min_confident_pixels = 100;
  // sim3 / sl4-points: at most this many point pairs (an even pixel stride),
  // which bounds the cost of full-resolution frames.
  int max_points = 20000;
  // sl4-points: at most this many RANSAC iterations over minimal 5-point
  // DLT samples (fewer when ransac_confidence is reached).
  int ransac_iterations = 500;
  // sl4-points: stop once an all-inlier sample has been drawn with this
  // probability (the usual adaptive RANSAC bound).
  double ransac_confidence = 0.999;
  // sl4-points: inlier distance as a fraction of the median distance of the
  // previous copy's points from its camera (the submap scale is arbitrary).
  double ransac_inlier_fraction = 0.02;
  // sl4-points: the points count as planar when the smallest principal
  // standard deviation of either copy is below this fraction of the largest.
  double planarity_threshold = 0.01;
  // sl4-points: what to do with a planar (degenerate) overlap.
  DegeneratePolicy degenerate_policy = DegeneratePolicy::kError;
  // Seed of the RANSAC sampler (deterministic per edge).
  uint64_t seed = 0;

  bool Check(std::string* why) const;
};

// One copy of the overlap frame.
struct OverlapView {
  const FramePrediction* frame = nullptr;
  float confidence_threshold = 0.0f;  // that copy's submap's threshold
  int submap_index = -1;              // for messages
  int frame_index = -1;               // index within its submap, for messages
};

struct OverlapAlignment {
  AlignmentMethod method = AlignmentMethod::kCalibScale;
  // Z = H_previous^-1 H_current, unit determinant.
  Eigen::Matrix4d previous_from_current = Eigen::Matrix4d::Identity();
  // Relative scale of the previous copy over the current one (calib-scale:
  // s; sim3: the similarity's scale; sl4-points: cbrt(det) of its affine
  // part after fixing H33 = 1).
  double scale = 1.0;
  OverlapPixels pixels = OverlapPixels::kConfidentInBoth;
  int num_pixels = 0;   // pixel pairs used
  int num_inliers = 0;  // sl4-points: RANSAC inliers; others: num_pixels
  // sl4-points: sigma_max / sigma_14 of the normalised DLT system (large =
  // ill-conditioned); 0 for the other methods.
  double condition_number = 0.0;
  // sl4-points: smallest over largest principal standard deviation of the
  // points (the smaller of the two copies); 0 = exactly planar.
  double planarity = 0.0;
  bool degenerate = false;  // sl4-points found the points planar
  std::string note;         // fallbacks taken, degeneracy; empty when none
};

// Throws InputError naming `context` when K is not finite, singular
// (smallest over largest singular value below 1e-12) or has K33 == 0.
void CheckIntrinsics(const Eigen::Matrix3d& intrinsics,
                     const std::string& context);

// Relative scale of §4: the median over the chosen pixels of
// ||X_p(u,v)|| / ||K_p^-1 K_c X_c(u,v)||, with the fallbacks of §4. Pixels
// with non-finite or non-positive depth in either copy never count.
struct ScaleEstimate {
  double scale = 1.0;
  OverlapPixels pixels = OverlapPixels::kConfidentInBoth;
  int num_pixels = 0;
};
// Throws InputError naming both copies (submap, frame) when the frames differ
// in size, an intrinsic matrix is non-finite or singular, no pixel is usable
// even with C > 0, or the median is not a positive finite number.
ScaleEstimate EstimateOverlapScale(const OverlapView& previous,
                                   const OverlapView& current,
                                   int min_confident_pixels);

// [s K_p^-1 K_c 0; 0 1] normalised to SL(4). Throws InputError naming
// `context` when s is not a positive finite number or a K is singular.
Eigen::Matrix4d CalibScaleMeasurement(const Eigen::Matrix3d& previous_K,
                                      const Eigen::Matrix3d& current_K,
                                      double scale,
                                      const std::string& context);

// A 3-D projective transform estimated from point pairs.
struct HomographyEstimate {
  Eigen::Matrix4d target_from_source = Eigen::Matrix4d::Identity();  // SL(4)
  int num_inliers = 0;
  double condition_number = 0.0;  // as OverlapAlignment::condition_number
  double planarity = 0.0;         // as OverlapAlignment::planarity
  bool degenerate = false;
};
// target ~ G [source; 1]: RANSAC over 5-point DLT samples (5 points in
// general position fix the 15 DoF), then a DLT refit on all inliers, both on
// Hartley-normalised points. `inlier_distance` is in target units. Throws
// InputError naming `context` with fewer than 5 pairs, when the points are
// degenerate under DegeneratePolicy::kError ("degenerate": nearly planar), or
// when the estimate has det <= 0.
HomographyEstimate EstimateHomography3d(const Eigen::Matrix3Xd& source,
                                        const Eigen::Matrix3Xd& target,
                                        double inlier_distance,
                                        const AlignmentOptions& options,
                                        const std::string& context);

// The inter-edge measurement by options.method. Throws InputError naming both
// copies on bad input (see the functions above).
OverlapAlignment AlignOverlap(const OverlapView& previous,
                              const OverlapView& current,
                              const AlignmentOptions& options);

}  // namespace vggt_slam
