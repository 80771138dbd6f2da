#include "vggt_slam/backend/alignment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/statistics.h"

namespace vggt_slam {
namespace {

std::string Describe(const OverlapView& view) {
  std::ostringstream stream;
  stream << "submap " << view.submap_index << ", frame " << view.frame_index;
  if (view.frame != nullptr && view.frame->keyframe_index >= 0) {
    stream << " (keyframe " << view.frame->keyframe_index << ")";
  }
  return stream.str();
}

std::string DescribePair(const OverlapView& previous,
                         const OverlapView& current) {
  return "overlap between " + Describe(previous) + " and " + Describe(current);
}

void CheckViews(const OverlapView& previous, const OverlapView& current) {
  VGGT_SLAM_CHECK(previous.frame != nullptr && current.frame != nullptr,
                  "overlap views need frames");
  for (const OverlapView* view : {&previous, &current}) {
    const FramePrediction& frame = *view->frame;
    if (frame.depth.size() == 0 ||
        frame.depth.rows() != frame.confidence.rows() ||
        frame.depth.cols() != frame.confidence.cols()) {
      VGGT_SLAM_THROW_INPUT(Describe(*view)
                            << ": depth " << frame.depth.cols() << "x"
                            << frame.depth.rows() << " and confidence "
                            << frame.confidence.cols() << "x"
                            << frame.confidence.rows()
                            << " must be non-empty and of equal size");
    }
    CheckIntrinsics(frame.intrinsics, Describe(*view));
  }
  if (previous.frame->depth.rows() != current.frame->depth.rows() ||
      previous.frame->depth.cols() != current.frame->depth.cols()) {
    VGGT_SLAM_THROW_INPUT(
        DescribePair(previous, current)
        << ": the two copies have different sizes (" << previous.frame->width()
        << "x" << previous.frame->height() << " and " << current.frame->width()
        << "x" << current.frame->height()
        << "); both must come from the same image grid");
  }
}

bool UsableDepth(float depth) { return std::isfinite(depth) && depth > 0.0f; }

// The pixels (row-major indices) of the first set of §4's fallback chain that
// has at least `min_pixels` members; the last set (C > 0) is used whatever
// its size. Pixels without a positive finite depth in both copies never count.
struct PixelSelection {
  std::vector<int> pixels;
  OverlapPixels set = OverlapPixels::kConfidentInBoth;
};
PixelSelection SelectOverlapPixels(const OverlapView& previous,
                                   const OverlapView& current,
                                   int min_pixels) {
  const ImageF& depth_p = previous.frame->depth;
  const ImageF& depth_c = current.frame->depth;
  const ImageF& conf_p = previous.frame->confidence;
  const ImageF& conf_c = current.frame->confidence;
  const int size = static_cast<int>(depth_p.size());
  auto in_set = [&](int i, OverlapPixels set) {
    if (!UsableDepth(depth_p.data()[i]) || !UsableDepth(depth_c.data()[i])) {
      return false;
    }
    const float cp = conf_p.data()[i];
    const float cc = conf_c.data()[i];
    switch (set) {
      case OverlapPixels::kConfidentInBoth:
        return cp > previous.confidence_threshold &&
               cc > current.confidence_threshold;
      case OverlapPixels::kConfidentInPrevious:
        return cp > previous.confidence_threshold;
      case OverlapPixels::kPositiveConfidence:
        return cp > 0.0f && cc > 0.0f;
    }
    return false;
  };
  PixelSelection selection;
  for (OverlapPixels set : {OverlapPixels::kConfidentInBoth,
                            OverlapPixels::kConfidentInPrevious,
                            OverlapPixels::kPositiveConfidence}) {
    selection.pixels.clear();
    selection.set = set;
    for (int i = 0; i < size; ++i) {
      if (in_set(i, set)) selection.pixels.push_back(i);
    }
    if (static_cast<int>(selection.pixels.size()) >= min_pixels) break;
  }
  if (selection.pixels.empty()) {
    VGGT_SLAM_THROW_INPUT(
        DescribePair(previous, current)
        << ": too few confident overlap pixels: none has C > 0 and a "
           "positive finite depth in both copies (needed "
        << min_pixels << " confident in both, or in the previous copy)");
  }
  return selection;
}

std::string PixelNote(OverlapPixels set, int count, int min_pixels) {
  switch (set) {
    case OverlapPixels::kConfidentInBoth:
      return "";
    case OverlapPixels::kConfidentInPrevious:
      return "fewer than " + std::to_string(min_pixels) +
             " pixels confident in both copies; used the " +
             std::to_string(count) + " confident in the previous copy";
    case OverlapPixels::kPositiveConfidence:
      return "fewer than " + std::to_string(min_pixels) +
             " confident pixels; used the " + std::to_string(count) +
             " with C > 0";
  }
  return "";
}

// Points of the selected pixels in each copy's camera, at most max_points of
// them (an even stride through the selection).
void CollectPoints(const OverlapView& previous,
                   const OverlapView& current,
                   const PixelSelection& selection,
                   int max_points,
                   Eigen::Matrix3Xd* previous_points,
                   Eigen::Matrix3Xd* current_points) {
  const size_t n = selection.pixels.size();
  const size_t stride =
      std::max<size_t>(1,
                       (n + static_cast<size_t>(max_points) - 1) /
                           static_cast<size_t>(max_points));
  const int count = static_cast<int>((n + stride - 1) / stride);
  previous_points->resize(3, count);
  current_points->resize(3, count);
  const Eigen::Matrix3d previous_k_inverse =
      previous.frame->intrinsics.inverse();
  const Eigen::Matrix3d current_k_inverse = current.frame->intrinsics.inverse();
  const int width = previous.frame->width();
  for (int k = 0; k < count; ++k) {
    const int pixel = selection.pixels[static_cast<size_t>(k) * stride];
    const Eigen::Vector3d homogeneous(pixel % width, pixel / width, 1.0);
    previous_points->col(k) = previous.frame->depth.data()[pixel] *
                              (previous_k_inverse * homogeneous);
    current_points->col(k) =
        current.frame->depth.data()[pixel] * (current_k_inverse * homogeneous);
  }
}

// Similarity N (4x4) with N p = (p - centroid) * sqrt(3) / mean distance, so
// the normalised points have centroid 0 and mean distance sqrt(3) (Hartley).
Eigen::Matrix4d NormalizingTransform(const Eigen::Matrix3Xd& points) {
  const Eigen::Vector3d centroid = points.rowwise().mean();
  const double mean_distance =
      (points.colwise() - centroid).colwise().norm().mean();
  const double scale =
      mean_distance > 0.0 ? std::sqrt(3.0) / mean_distance : 1.0;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  transform.topLeftCorner<3, 3>() *= scale;
  transform.topRightCorner<3, 1>() = -scale * centroid;
  return transform;
}

Eigen::Matrix3Xd Apply(const Eigen::Matrix4d& transform,
                       const Eigen::Matrix3Xd& points) {
  return (transform.topLeftCorner<3, 3>() * points).colwise() +
         Eigen::Vector3d(transform.topRightCorner<3, 1>());
}

// Smallest over largest principal standard deviation (0 = planar).
double Planarity(const Eigen::Matrix3Xd& points) {
  const Eigen::Vector3d centroid = points.rowwise().mean();
  const Eigen::Matrix3Xd centered = points.colwise() - centroid;
  const Eigen::Matrix3d covariance =
      centered * centered.transpose() / static_cast<double>(points.cols());
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance)
          .eigenvalues()
          .cwiseMax(0.0);
  if (!(eigenvalues[2] > 0.0)) return 0.0;
  return std::sqrt(eigenvalues[0] / eigenvalues[2]);
}

// The three DLT rows of one pair: (G x)_i - y_i (G x)_4 = 0 on the row-major
// entries of G, with x = [source; 1] and y the target.
void AddDltRows(const Eigen::Vector3d& source,
                const Eigen::Vector3d& target,
                Eigen::Matrix<double, 16, 16>* normal_matrix,
                Eigen::Matrix<double, Eigen::Dynamic, 16>* rows,
                int first_row) {
  const Eigen::Vector4d x = source.homogeneous();
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix<double, 1, 16> row = Eigen::Matrix<double, 1, 16>::Zero();
    row.segment<4>(4 * i) = x.transpose();
    row.segment<4>(12) = -target[i] * x.transpose();
    if (normal_matrix != nullptr) {
      normal_matrix->selfadjointView<Eigen::Upper>().rankUpdate(
          row.transpose());
    }
    if (rows != nullptr) rows->row(first_row + i) = row;
  }
}

Eigen::Matrix4d FromRowMajor(const Eigen::Matrix<double, 16, 1>& entries) {
  return Eigen::Map<const Matrix4dRowMajor>(entries.data());
}

// Minimal solve: the null vector of the 15x16 system of five pairs.
Eigen::Matrix4d SolveMinimal(const Eigen::Matrix3Xd& source,
                             const Eigen::Matrix3Xd& target,
                             const int* indices) {
  Eigen::Matrix<double, Eigen::Dynamic, 16> rows(15, 16);
  for (int k = 0; k < 5; ++k) {
    AddDltRows(
        source.col(indices[k]), target.col(indices[k]), nullptr, &rows, 3 * k);
  }
  // Pad to square so that the full V of the SVD holds the null vector.
  Eigen::Matrix<double, 16, 16> square = Eigen::Matrix<double, 16, 16>::Zero();
  square.topRows<15>() = rows;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 16, 16>> svd(
      square, Eigen::ComputeFullV);
  return FromRowMajor(svd.matrixV().col(15));
}

// Least-squares DLT over the given pairs; returns the estimate and
// sigma_max / sigma_14 of the (normalised) system.
Eigen::Matrix4d SolveLeastSquares(const Eigen::Matrix3Xd& source,
                                  const Eigen::Matrix3Xd& target,
                                  const std::vector<int>& indices,
                                  double* condition_number) {
  Eigen::Matrix<double, 16, 16> normal_matrix =
      Eigen::Matrix<double, 16, 16>::Zero();
  for (int index : indices) {
    AddDltRows(
        source.col(index), target.col(index), &normal_matrix, nullptr, 0);
  }
  normal_matrix = normal_matrix.selfadjointView<Eigen::Upper>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 16, 16>> solver(
      normal_matrix);
  // Eigenvalues ascending: [0] ~ 0 for exact data, [1] measures how well the
  // solution is separated from the rest (sigma_14 in descending order).
  const Eigen::Matrix<double, 16, 1> eigenvalues =
      solver.eigenvalues().cwiseMax(0.0);
  *condition_number = eigenvalues[1] > 0.0
                          ? std::sqrt(eigenvalues[15] / eigenvalues[1])
                          : std::numeric_limits<double>::infinity();
  return FromRowMajor(solver.eigenvectors().col(0));
}

// Distances ||y - dehom(G [x; 1])|| (infinite for points mapped to infinity).
Eigen::VectorXd TransferErrors(const Eigen::Matrix4d& target_from_source,
                               const Eigen::Matrix3Xd& source,
                               const Eigen::Matrix3Xd& target) {
  const Eigen::Matrix4Xd mapped =
      target_from_source * source.colwise().homogeneous();
  Eigen::VectorXd errors(source.cols());
  for (int i = 0; i < source.cols(); ++i) {
    const double w = mapped(3, i);
    errors[i] = std::abs(w) > 1e-300
                    ? (mapped.col(i).head<3>() / w - target.col(i)).norm()
                    : std::numeric_limits<double>::infinity();
  }
  return errors;
}

std::vector<int> Inliers(const Eigen::VectorXd& errors, double threshold) {
  std::vector<int> inliers;
  for (int i = 0; i < errors.size(); ++i) {
    if (errors[i] < threshold) inliers.push_back(i);
  }
  return inliers;
}

}  // namespace

const char* AlignmentMethodName(AlignmentMethod method) {
  switch (method) {
    case AlignmentMethod::kCalibScale:
      return "calib-scale";
    case AlignmentMethod::kSim3:
      return "sim3";
    case AlignmentMethod::kSl4Points:
      return "sl4-points";
  }
  return "unknown";
}

const char* DegeneratePolicyName(DegeneratePolicy policy) {
  return policy == DegeneratePolicy::kUseEstimate ? "use-estimate" : "error";
}

DegeneratePolicy ParseDegeneratePolicy(const std::string& name) {
  for (DegeneratePolicy policy :
       {DegeneratePolicy::kError, DegeneratePolicy::kUseEstimate}) {
    if (name == DegeneratePolicyName(policy)) return policy;
  }
  VGGT_SLAM_THROW_INPUT("unknown degenerate policy '"
                        << name << "'; valid: error, use-estimate");
}

AlignmentMethod ParseAlignmentMethod(const std::string& name,
                                     const std::string& option) {
  for (AlignmentMethod method : {AlignmentMethod::kCalibScale,
                                 AlignmentMethod::kSim3,
                                 AlignmentMethod::kSl4Points}) {
    if (name == AlignmentMethodName(method)) return method;
  }
  VGGT_SLAM_THROW_INPUT(option << ": unknown alignment '" << name
                               << "'; expected calib-scale, sim3 or "
                                  "sl4-points");
}

const char* OverlapPixelsName(OverlapPixels pixels) {
  switch (pixels) {
    case OverlapPixels::kConfidentInBoth:
      return "confident-in-both";
    case OverlapPixels::kConfidentInPrevious:
      return "confident-in-previous";
    case OverlapPixels::kPositiveConfidence:
      return "positive-confidence";
  }
  return "unknown";
}

bool AlignmentOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      min_confident_pixels >= 1, min_confident_pixels, ">= 1");
  VGGT_SLAM_CHECK_OPTION(max_points >= 5, max_points, ">= 5");
  VGGT_SLAM_CHECK_OPTION(ransac_iterations >= 1, ransac_iterations, ">= 1");
  VGGT_SLAM_CHECK_OPTION(ransac_confidence > 0.0 && ransac_confidence < 1.0,
                         ransac_confidence,
                         "in (0, 1)");
  VGGT_SLAM_CHECK_OPTION(
      ransac_inlier_fraction > 0.0, ransac_inlier_fraction, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      planarity_threshold >= 0.0 && planarity_threshold < 1.0,
      planarity_threshold,
      "in [0, 1)");
  return true;
}

void CheckIntrinsics(const Eigen::Matrix3d& intrinsics,
                     const std::string& context) {
  if (!intrinsics.allFinite()) {
    VGGT_SLAM_THROW_INPUT(context << ": intrinsic matrix has non-finite "
                                     "entries; expected finite focal lengths "
                                     "and principal point");
  }
  const Eigen::Vector3d singular_values =
      Eigen::JacobiSVD<Eigen::Matrix3d>(intrinsics).singularValues();
  if (!(singular_values[2] > 1e-12 * singular_values[0]) ||
      intrinsics(2, 2) == 0.0) {
    VGGT_SLAM_THROW_INPUT(
        context << ": intrinsic matrix is singular (focal " << intrinsics(0, 0)
                << ", " << intrinsics(1, 1) << ", K33 " << intrinsics(2, 2)
                << "); expected non-zero focal lengths");
  }
}

ScaleEstimate EstimateOverlapScale(const OverlapView& previous,
                                   const OverlapView& current,
                                   int min_confident_pixels) {
  CheckViews(previous, current);
  const PixelSelection selection =
      SelectOverlapPixels(previous, current, min_confident_pixels);
  // K_p^-1 K_c X_c = D_c K_p^-1 [u v 1] lies on the same ray as
  // X_p = D_p K_p^-1 [u v 1], so ||X_p|| / ||K_p^-1 K_c X_c|| is exactly
  // D_p / D_c for positive depths: no per-pixel 3-vectors needed.
  std::vector<double> ratios;
  ratios.reserve(selection.pixels.size());
  for (int pixel : selection.pixels) {
    ratios.push_back(static_cast<double>(previous.frame->depth.data()[pixel]) /
                     static_cast<double>(current.frame->depth.data()[pixel]));
  }
  ScaleEstimate estimate;
  estimate.scale = Median(std::move(ratios));
  estimate.pixels = selection.set;
  estimate.num_pixels = static_cast<int>(selection.pixels.size());
  if (!(estimate.scale > 0.0) || !std::isfinite(estimate.scale)) {
    VGGT_SLAM_THROW_INPUT(DescribePair(previous, current)
                          << ": relative scale " << estimate.scale
                          << " is not a positive finite number");
  }
  return estimate;
}

Eigen::Matrix4d CalibScaleMeasurement(const Eigen::Matrix3d& previous_K,
                                      const Eigen::Matrix3d& current_K,
                                      double scale,
                                      const std::string& context) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    VGGT_SLAM_THROW_INPUT(context << ": scale " << scale
                                  << " must be a positive finite number");
  }
  CheckIntrinsics(previous_K, context + " (previous copy)");
  CheckIntrinsics(current_K, context + " (current copy)");
  Eigen::Matrix4d measurement = Eigen::Matrix4d::Identity();
  measurement.topLeftCorner<3, 3>() = scale * previous_K.lu().solve(current_K);
  return NormalizeSl4(measurement, context);
}

HomographyEstimate EstimateHomography3d(const Eigen::Matrix3Xd& source,
                                        const Eigen::Matrix3Xd& target,
                                        double inlier_distance,
                                        const AlignmentOptions& options,
                                        const std::string& context) {
  const int n = static_cast<int>(source.cols());
  if (n != target.cols() || n < 5) {
    VGGT_SLAM_THROW_INPUT(context << ": sl4-points needs at least 5 point "
                                     "pairs (5 points in general position fix "
                                     "a 3-D homography), got "
                                  << n << " and " << target.cols());
  }
  HomographyEstimate estimate;
  estimate.planarity = std::min(Planarity(source), Planarity(target));
  estimate.degenerate = estimate.planarity < options.planarity_threshold;
  if (estimate.degenerate &&
      options.degenerate_policy == DegeneratePolicy::kError) {
    VGGT_SLAM_THROW_INPUT(
        context << ": sl4-points is degenerate: the " << n
                << " overlap points are nearly planar (planarity "
                << estimate.planarity << " < " << options.planarity_threshold
                << "), so a 3-D homography is not determined; use "
                   "--alignment calib-scale or sim3");
  }

  const Eigen::Matrix4d source_normalizer = NormalizingTransform(source);
  const Eigen::Matrix4d target_normalizer = NormalizingTransform(target);
  const Eigen::Matrix3Xd source_n = Apply(source_normalizer, source);
  const Eigen::Matrix3Xd target_n = Apply(target_normalizer, target);
  const double threshold_n = inlier_distance * target_normalizer(0, 0);

  // RANSAC on minimal samples, scored by inlier count.
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::vector<int> best_inliers;
  int max_iterations = options.ransac_iterations;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    int sample[5];
    for (int k = 0; k < 5; ++k) {
      bool fresh = false;
      while (!fresh) {
        sample[k] = pick(rng);
        fresh = std::find(sample, sample + k, sample[k]) == sample + k;
      }
    }
    const Eigen::Matrix4d candidate = SolveMinimal(source_n, target_n, sample);
    std::vector<int> inliers =
        Inliers(TransferErrors(candidate, source_n, target_n), threshold_n);
    if (inliers.size() > best_inliers.size()) {
      best_inliers = std::move(inliers);
      const double inlier_ratio =
          static_cast<double>(best_inliers.size()) / static_cast<double>(n);
      const double all_inlier_sample = std::pow(inlier_ratio, 5);
      if (all_inlier_sample >= 1.0 - 1e-12) break;
      const double needed = std::log(1.0 - options.ransac_confidence) /
                            std::log(1.0 - all_inlier_sample);
      // Clamp in floating point: `needed` is huge for low inlier ratios.
      max_iterations = static_cast<int>(
          std::min(static_cast<double>(options.ransac_iterations),
                   std::ceil(std::max(needed, 1.0))));
    }
  }
  if (best_inliers.size() < 5) {
    VGGT_SLAM_THROW_INPUT(context << ": sl4-points found no 5-point sample "
                                     "with enough inliers among "
                                  << n << " pairs");
  }
  // Refit on the inliers, then once more on the refit's inliers.
  Eigen::Matrix4d target_from_source_n;
  for (int round = 0; round < 2; ++round) {
    target_from_source_n = SolveLeastSquares(
        source_n, target_n, best_inliers, &estimate.condition_number);
    std::vector<int> inliers = Inliers(
        TransferErrors(target_from_source_n, source_n, target_n), threshold_n);
    if (inliers.size() < 5) break;
    best_inliers = std::move(inliers);
  }
  estimate.num_inliers = static_cast<int>(best_inliers.size());

  Eigen::Matrix4d target_from_source =
      target_normalizer.inverse() * target_from_source_n * source_normalizer;
  // G and -G are the same projective map (and, in 4-D, have the same
  // determinant): fix the sign so that inliers keep a positive w.
  const Eigen::Matrix4Xd mapped =
      target_from_source * source.colwise().homogeneous();
  int negative = 0;
  for (int index : best_inliers) negative += mapped(3, index) < 0.0 ? 1 : 0;
  if (2 * negative > static_cast<int>(best_inliers.size())) {
    target_from_source = -target_from_source;
  }
  const double det = target_from_source.determinant();
  if (!(det > 0.0)) {
    VGGT_SLAM_THROW_INPUT(
        context << ": sl4-points homography has determinant " << det
                << " <= 0 (orientation-reversing or singular"
                << (estimate.degenerate ? ", from degenerate planar points"
                                        : "")
                << "); it has no SL(4) representative");
  }
  estimate.target_from_source = NormalizeSl4(target_from_source, context);
  return estimate;
}

OverlapAlignment AlignOverlap(const OverlapView& previous,
                              const OverlapView& current,
                              const AlignmentOptions& options) {
  const std::string context = DescribePair(previous, current);
  OverlapAlignment alignment;
  alignment.method = options.method;
  if (options.method == AlignmentMethod::kCalibScale) {
    const ScaleEstimate scale =
        EstimateOverlapScale(previous, current, options.min_confident_pixels);
    alignment.scale = scale.scale;
    alignment.pixels = scale.pixels;
    alignment.num_pixels = scale.num_pixels;
    alignment.num_inliers = scale.num_pixels;
    alignment.previous_from_current =
        CalibScaleMeasurement(previous.frame->intrinsics,
                              current.frame->intrinsics,
                              scale.scale,
                              context);
    alignment.note =
        PixelNote(scale.pixels, scale.num_pixels, options.min_confident_pixels);
    return alignment;
  }

  CheckViews(previous, current);
  const PixelSelection selection =
      SelectOverlapPixels(previous, current, options.min_confident_pixels);
  alignment.pixels = selection.set;
  alignment.num_pixels = static_cast<int>(selection.pixels.size());
  alignment.note = PixelNote(
      selection.set, alignment.num_pixels, options.min_confident_pixels);
  Eigen::Matrix3Xd previous_points;
  Eigen::Matrix3Xd current_points;
  CollectPoints(previous,
                current,
                selection,
                options.max_points,
                &previous_points,
                &current_points);

  if (options.method == AlignmentMethod::kSim3) {
    const Sim3d previous_from_current = EstimateSimilarity(
        current_points, previous_points, true, context.c_str());
    alignment.scale = previous_from_current.scale;
    alignment.num_inliers = alignment.num_pixels;
    alignment.previous_from_current =
        Sl4FromSim3(previous_from_current, context);
    return alignment;
  }

  std::vector<double> distances(static_cast<size_t>(previous_points.cols()));
  for (int i = 0; i < previous_points.cols(); ++i) {
    distances[static_cast<size_t>(i)] = previous_points.col(i).norm();
  }
  const double inlier_distance =
      options.ransac_inlier_fraction * Median(std::move(distances));
  const HomographyEstimate homography = EstimateHomography3d(
      current_points, previous_points, inlier_distance, options, context);
  alignment.previous_from_current = homography.target_from_source;
  alignment.num_inliers = homography.num_inliers;
  alignment.condition_number = homography.condition_number;
  alignment.planarity = homography.planarity;
  alignment.degenerate = homography.degenerate;
  const Eigen::Matrix4d& z = homography.target_from_source;
  alignment.scale =
      z(3, 3) != 0.0
          ? std::cbrt((z.topLeftCorner<3, 3>() / z(3, 3)).determinant())
          : 0.0;
  if (homography.degenerate) {
    const std::string degenerate_note =
        "degenerate: overlap points nearly planar (planarity " +
        std::to_string(homography.planarity) + "); estimate not determined";
    alignment.note = alignment.note.empty()
                         ? degenerate_note
                         : alignment.note + "; " + degenerate_note;
  }
  return alignment;
}

}  // namespace vggt_slam
