#include "vggt_slam/backend/alignment.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

constexpr int kWidth = 40;
constexpr int kHeight = 30;

Eigen::Matrix3d Intrinsics(double focal_x, double focal_y) {
  Eigen::Matrix3d k;
  k << focal_x, 0.0, kWidth / 2.0, 0.0, focal_y, kHeight / 2.0, 0.0, 0.0, 1.0;
  return k;
}

// A non-planar depth field (a tilted, bumpy surface) in metres.
ImageF TrueDepth() {
  ImageF depth(kHeight, kWidth);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      depth(v, u) = static_cast<float>(
          2.0 + 0.03 * u + 0.5 * std::sin(0.4 * u) * std::cos(0.3 * v));
    }
  }
  return depth;
}

// The two copies of an overlap frame: the same image, predicted by two
// submaps with their own scale and focal length.
struct OverlapPair {
  FramePrediction previous;
  FramePrediction current;
  double true_scale = 0.0;  // depth_previous / depth_current
};

OverlapPair MakePair(double previous_scale,
                     double current_scale,
                     double previous_focal,
                     double current_focal) {
  OverlapPair pair;
  pair.previous.depth = TrueDepth() * static_cast<float>(previous_scale);
  pair.current.depth = TrueDepth() * static_cast<float>(current_scale);
  pair.previous.confidence = ImageF::Constant(kHeight, kWidth, 5.0f);
  pair.current.confidence = ImageF::Constant(kHeight, kWidth, 5.0f);
  pair.previous.intrinsics = Intrinsics(previous_focal, previous_focal * 1.01);
  pair.current.intrinsics = Intrinsics(current_focal, current_focal * 0.99);
  pair.previous.keyframe_index = pair.current.keyframe_index = 16;
  pair.true_scale = previous_scale / current_scale;
  return pair;
}

OverlapView View(const FramePrediction& frame, int submap, int frame_index) {
  return OverlapView{&frame, 1.0f, submap, frame_index};
}

Eigen::Vector3d Point(const FramePrediction& frame, int u, int v) {
  return frame.depth(v, u) *
         (frame.intrinsics.inverse() * Eigen::Vector3d(u, v, 1.0));
}

// max over pixels of || dehom(Z [X_c; 1]) - X_p || / ||X_p||.
double MaxTransferError(const Eigen::Matrix4d& previous_from_current,
                        const OverlapPair& pair) {
  double worst = 0.0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const Eigen::Vector3d x_p = Point(pair.previous, u, v);
      const Eigen::Vector3d mapped =
          (previous_from_current * Point(pair.current, u, v).homogeneous())
              .hnormalized();
      worst = std::max(worst, (mapped - x_p).norm() / x_p.norm());
    }
  }
  return worst;
}

std::string Message(const std::function<void()>& run) {
  try {
    run();
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

TEST(EstimateOverlapScale, RecoversTheDepthRatioAcrossIntrinsics) {
  const OverlapPair pair = MakePair(1.7, 0.6, 300.0, 340.0);
  const ScaleEstimate estimate = EstimateOverlapScale(
      View(pair.previous, 2, 16), View(pair.current, 3, 0), 100);
  EXPECT_NEAR(estimate.scale, pair.true_scale, 1e-6);
  EXPECT_EQ(estimate.pixels, OverlapPixels::kConfidentInBoth);
  EXPECT_EQ(estimate.num_pixels, kWidth * kHeight);
}

TEST(EstimateOverlapScale, IsTheMedianOfThePerPixelRatios) {
  // 1200 pixels: 600 with ratio 2, 400 with 3, 200 with 10. numpy's median
  // of an even count averages the middle pair: (2 + 3) / 2.
  OverlapPair pair = MakePair(1.0, 1.0, 300.0, 300.0);
  int i = 0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u, ++i) {
      const float ratio = i < 600 ? 2.0f : (i < 1000 ? 3.0f : 10.0f);
      pair.previous.depth(v, u) = pair.current.depth(v, u) * ratio;
    }
  }
  const ScaleEstimate estimate = EstimateOverlapScale(
      View(pair.previous, 0, 16), View(pair.current, 1, 0), 100);
  EXPECT_NEAR(estimate.scale, 2.5, 1e-6);
}

TEST(EstimateOverlapScale, FallsBackToPreviousConfidenceThenPositive) {
  OverlapPair pair = MakePair(2.0, 1.0, 300.0, 300.0);
  // Only 50 pixels confident in the current copy (< 100): use the previous
  // copy's confident pixels.
  pair.current.confidence.setConstant(0.5f);
  pair.current.confidence.block(0, 0, 5, 10).setConstant(5.0f);
  ScaleEstimate estimate = EstimateOverlapScale(
      View(pair.previous, 0, 16), View(pair.current, 1, 0), 100);
  EXPECT_EQ(estimate.pixels, OverlapPixels::kConfidentInPrevious);
  EXPECT_EQ(estimate.num_pixels, kWidth * kHeight);
  EXPECT_NEAR(estimate.scale, 2.0, 1e-6);
  // Previous copy unconfident too: all pixels with C > 0 (here all but 30).
  pair.previous.confidence.setConstant(0.5f);
  pair.previous.confidence.row(0).setZero();
  pair.previous.depth.row(0).setConstant(100.0f);  // would spoil the median
  estimate = EstimateOverlapScale(
      View(pair.previous, 0, 16), View(pair.current, 1, 0), 100);
  EXPECT_EQ(estimate.pixels, OverlapPixels::kPositiveConfidence);
  EXPECT_EQ(estimate.num_pixels, kWidth * (kHeight - 1));
  EXPECT_NEAR(estimate.scale, 2.0, 1e-6);
}

TEST(EstimateOverlapScale, TooFewConfidentPixelsNamesSubmapAndFrame) {
  // No pixel with C > 0 in both copies: every fallback is empty.
  OverlapPair pair = MakePair(2.0, 1.0, 300.0, 300.0);
  pair.current.confidence.setZero();
  pair.previous.confidence.setConstant(0.5f);
  const std::string message = Message([&] {
    EstimateOverlapScale(
        View(pair.previous, 4, 16), View(pair.current, 5, 0), 100);
  });
  EXPECT_NE(message.find("too few confident overlap pixels"), std::string::npos)
      << message;
  EXPECT_NE(message.find("submap 4, frame 16 (keyframe 16)"), std::string::npos)
      << message;
  EXPECT_NE(message.find("submap 5, frame 0"), std::string::npos) << message;
}

TEST(EstimateOverlapScale, NonPositiveDepthNeverCounts) {
  // A copy with negative depth everywhere gives no positive scale.
  OverlapPair pair = MakePair(2.0, 1.0, 300.0, 300.0);
  pair.current.depth *= -1.0f;
  const std::string message = Message([&] {
    EstimateOverlapScale(
        View(pair.previous, 1, 16), View(pair.current, 2, 0), 100);
  });
  EXPECT_NE(message.find("submap 2, frame 0"), std::string::npos) << message;
  EXPECT_NE(message.find("positive finite depth"), std::string::npos)
      << message;
}

TEST(CheckIntrinsics, RejectsSingularAndNonFiniteMatrices) {
  OverlapPair pair = MakePair(2.0, 1.0, 300.0, 300.0);
  pair.current.intrinsics(0, 0) = 0.0;
  std::string message = Message([&] {
    EstimateOverlapScale(
        View(pair.previous, 1, 16), View(pair.current, 2, 0), 100);
  });
  EXPECT_NE(message.find("submap 2, frame 0 (keyframe 16): intrinsic matrix is "
                         "singular"),
            std::string::npos)
      << message;
  pair.current.intrinsics(0, 0) = std::numeric_limits<double>::infinity();
  message = Message([&] {
    EstimateOverlapScale(
        View(pair.previous, 1, 16), View(pair.current, 2, 0), 100);
  });
  EXPECT_NE(message.find("submap 2, frame 0 (keyframe 16): intrinsic matrix "
                         "has non-finite"),
            std::string::npos)
      << message;
  EXPECT_NO_THROW(CheckIntrinsics(Intrinsics(500, 500), "ok"));
}

TEST(CalibScaleMeasurement, MapsCurrentPointsOntoPreviousPoints) {
  const OverlapPair pair = MakePair(1.7, 0.6, 300.0, 340.0);
  const Eigen::Matrix4d z = CalibScaleMeasurement(
      pair.previous.intrinsics, pair.current.intrinsics, pair.true_scale, "e");
  EXPECT_NEAR(z.determinant(), 1.0, 1e-12);
  EXPECT_LT(MaxTransferError(z, pair), 1e-6);
  // [s K_p^-1 K_c 0; 0 1] up to the SL(4) scale.
  Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
  expected.topLeftCorner<3, 3>() = pair.true_scale *
                                   pair.previous.intrinsics.inverse() *
                                   pair.current.intrinsics;
  EXPECT_LT((z / z(3, 3) - expected).norm(), 1e-12);
}

TEST(CalibScaleMeasurement, RejectsNonPositiveScale) {
  const Eigen::Matrix3d k = Intrinsics(300, 300);
  for (double scale : {0.0, -2.0, std::numeric_limits<double>::quiet_NaN()}) {
    const std::string message = Message(
        [&] { CalibScaleMeasurement(k, k, scale, "submap 3, frame 0"); });
    EXPECT_NE(message.find("submap 3, frame 0: scale"), std::string::npos)
        << message;
  }
}

TEST(AlignOverlap, AllMethodsRecoverTheNoiseFreeOverlap) {
  // Same calibration in both copies: a pure scale, which all three model.
  OverlapPair pair = MakePair(1.7, 0.6, 300.0, 300.0);
  pair.current.intrinsics = pair.previous.intrinsics;
  for (AlignmentMethod method : {AlignmentMethod::kCalibScale,
                                 AlignmentMethod::kSim3,
                                 AlignmentMethod::kSl4Points}) {
    AlignmentOptions options;
    options.method = method;
    const OverlapAlignment alignment = AlignOverlap(
        View(pair.previous, 0, 16), View(pair.current, 1, 0), options);
    EXPECT_EQ(alignment.method, method);
    EXPECT_LT(MaxTransferError(alignment.previous_from_current, pair), 1e-6)
        << AlignmentMethodName(method);
    EXPECT_NEAR(alignment.scale, pair.true_scale, 1e-6)
        << AlignmentMethodName(method);
    EXPECT_FALSE(alignment.degenerate);
    EXPECT_TRUE(alignment.note.empty()) << alignment.note;
  }
}

TEST(AlignOverlap, Sl4PointsModelsFocalDifferencesThatSim3Cannot) {
  // Different focal lengths: the true relation is affine (K_p^-1 K_c), which
  // sl4-points and calib-scale represent and a similarity does not.
  const OverlapPair pair = MakePair(1.0, 1.0, 300.0, 360.0);
  AlignmentOptions options;
  options.method = AlignmentMethod::kSl4Points;
  const OverlapAlignment sl4 = AlignOverlap(
      View(pair.previous, 0, 16), View(pair.current, 1, 0), options);
  EXPECT_LT(MaxTransferError(sl4.previous_from_current, pair), 1e-6);
  EXPECT_GT(sl4.condition_number, 1.0);
  EXPECT_TRUE(std::isfinite(sl4.condition_number));
  EXPECT_GT(sl4.planarity, 0.01);
  options.method = AlignmentMethod::kSim3;
  const OverlapAlignment sim3 = AlignOverlap(
      View(pair.previous, 0, 16), View(pair.current, 1, 0), options);
  EXPECT_GT(MaxTransferError(sim3.previous_from_current, pair), 1e-3);
}

TEST(AlignOverlap, Sl4PointsReportsAPlanarOverlapAsDegenerate) {
  // The camera faces a wall: constant depth, all overlap points on a plane.
  OverlapPair pair = MakePair(1.5, 1.0, 300.0, 300.0);
  pair.previous.depth.setConstant(3.0f);
  pair.current.depth.setConstant(2.0f);
  AlignmentOptions options;
  options.method = AlignmentMethod::kSl4Points;
  const std::string message = Message([&] {
    AlignOverlap(View(pair.previous, 6, 16), View(pair.current, 7, 0), options);
  });
  EXPECT_NE(message.find("sl4-points is degenerate"), std::string::npos)
      << message;
  EXPECT_NE(message.find("submap 7, frame 0"), std::string::npos) << message;
  // calib-scale only needs the depth ratio and is unaffected.
  options.method = AlignmentMethod::kCalibScale;
  const OverlapAlignment calib = AlignOverlap(
      View(pair.previous, 6, 16), View(pair.current, 7, 0), options);
  EXPECT_NEAR(calib.scale, 1.5, 1e-6);
  EXPECT_LT(MaxTransferError(calib.previous_from_current, pair), 1e-6);
}

// Random non-planar points and a general 3-D homography (with projective
// part) that keeps them in front (w > 0).
struct HomographyProblem {
  Eigen::Matrix3Xd source;
  Eigen::Matrix3Xd target;
  Eigen::Matrix4d truth;
};
HomographyProblem MakeHomographyProblem(int n,
                                        double planar_thickness,
                                        unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  HomographyProblem problem;
  problem.truth << 1.1, 0.1, -0.2, 0.3, 0.05, 0.9, 0.1, -0.1, 0.2, -0.1, 1.2,
      0.5, 0.02, -0.03, 0.01, 1.0;
  problem.truth = NormalizeSl4(problem.truth, "truth");
  problem.source.resize(3, n);
  problem.target.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x(
        uniform(rng), uniform(rng), 2.0 + planar_thickness * uniform(rng));
    problem.source.col(i) = x;
    problem.target.col(i) = (problem.truth * x.homogeneous()).hnormalized();
  }
  return problem;
}

double HomographyError(const Eigen::Matrix4d& estimate,
                       const Eigen::Matrix4d& truth) {
  // Both unit-determinant; compare up to sign.
  return std::min((estimate - truth).norm(), (estimate + truth).norm()) /
         truth.norm();
}

TEST(EstimateHomography3d, RecoversAGeneralHomographyDespiteOutliers) {
  HomographyProblem problem = MakeHomographyProblem(400, 1.0, 21);
  AlignmentOptions options;
  HomographyEstimate clean = EstimateHomography3d(
      problem.source, problem.target, 0.01, options, "clean");
  EXPECT_LT(HomographyError(clean.target_from_source, problem.truth), 1e-9);
  EXPECT_EQ(clean.num_inliers, 400);
  // 30 % gross outliers.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(-3.0, 3.0);
  for (int i = 0; i < 120; ++i) {
    problem.target.col(i) += Eigen::Vector3d(uniform(rng), uniform(rng), 1.0);
  }
  const HomographyEstimate robust = EstimateHomography3d(
      problem.source, problem.target, 0.01, options, "outliers");
  EXPECT_LT(HomographyError(robust.target_from_source, problem.truth), 1e-9);
  EXPECT_EQ(robust.num_inliers, 280);
  EXPECT_FALSE(robust.degenerate);
}

TEST(EstimateHomography3d, DetectsPlanarDegeneracy) {
  const HomographyProblem problem = MakeHomographyProblem(300, 1e-4, 22);
  AlignmentOptions options;
  const std::string message = Message([&] {
    EstimateHomography3d(
        problem.source, problem.target, 0.01, options, "submap 7, frame 0");
  });
  EXPECT_NE(message.find("submap 7, frame 0: sl4-points is degenerate"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("planar"), std::string::npos) << message;
  options.degenerate_policy = DegeneratePolicy::kUseEstimate;
  try {
    const HomographyEstimate estimate = EstimateHomography3d(
        problem.source, problem.target, 0.01, options, "planar");
    EXPECT_TRUE(estimate.degenerate);
    EXPECT_LT(estimate.planarity, options.planarity_threshold);
  } catch (const InputError& error) {
    // A degenerate fit may also come out orientation-reversing; it must
    // then say so.
    EXPECT_NE(std::string(error.what()).find("determinant"), std::string::npos);
  }
}

TEST(EstimateHomography3d, RejectsOrientationReversingFits) {
  // A mirror (det < 0) has no SL(4) representative.
  HomographyProblem problem = MakeHomographyProblem(100, 1.0, 23);
  problem.target.row(0) *= -1.0;
  AlignmentOptions options;
  const std::string message = Message([&] {
    EstimateHomography3d(
        problem.source, problem.target, 0.01, options, "submap 9, frame 0");
  });
  EXPECT_NE(message.find("submap 9, frame 0: sl4-points homography has "
                         "determinant"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("<= 0"), std::string::npos) << message;
}

TEST(EstimateHomography3d, NeedsFivePairs) {
  const HomographyProblem problem = MakeHomographyProblem(4, 1.0, 24);
  EXPECT_THROW(
      EstimateHomography3d(
          problem.source, problem.target, 0.01, AlignmentOptions(), "four"),
      InputError);
}

TEST(AlignmentOptions, CheckAndNames) {
  AlignmentOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why));
  options.ransac_confidence = 1.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("ransac_confidence"), std::string::npos);
  EXPECT_EQ(ParseAlignmentMethod("sl4-points", "--alignment"),
            AlignmentMethod::kSl4Points);
  EXPECT_EQ(ParseAlignmentMethod("calib-scale", "--alignment"),
            AlignmentMethod::kCalibScale);
  EXPECT_EQ(ParseAlignmentMethod("sim3", "--alignment"),
            AlignmentMethod::kSim3);
  EXPECT_THROW(ParseAlignmentMethod("sl4", "--alignment"), InputError);
}

}  // namespace
}  // namespace vggt_slam
