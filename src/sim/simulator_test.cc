#include "vggt_slam/sim/simulator.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// 1.3 laps on a circle of radius 1.2 m, looking outwards, poses every 2 deg:
// the second lap revisits the first one's places.
Trajectory CircleTrajectory(double laps = 1.3) {
  Trajectory trajectory;
  const int count = static_cast<int>(laps * 180);
  for (int i = 0; i < count; ++i) {
    const double theta = i * M_PI / 90.0;
    Rigid3d pose = Rigid3d::Identity();
    pose.linear().col(0) =
        Eigen::Vector3d(-std::sin(theta), std::cos(theta), 0);
    pose.linear().col(1) = Eigen::Vector3d(0, 0, 1);
    pose.linear().col(2) = Eigen::Vector3d(std::cos(theta), std::sin(theta), 0);
    pose.translation() = Eigen::Vector3d(1.2 * std::cos(theta),
                                         1.2 * std::sin(theta),
                                         0.1 * std::sin(3 * theta));
    trajectory.timestamps_s.push_back(1000.0 + 0.1 * i);
    trajectory.world_from_cam.push_back(pose);
  }
  return trajectory;
}

struct Fixture {
  explicit Fixture(const SimNoiseOptions& noise,
                   uint64_t seed = 0,
                   double laps = 1.3)
      : trajectory(CircleTrajectory(laps)),
        scene(MakeRoomAroundTrajectory(trajectory.world_from_cam)),
        sequence(SimSequence::FromTrajectory(
            trajectory, scene, TumDefaultIntrinsics(), 640, 480)),
        simulator(sequence, Options(noise, seed)) {}
  static SubmapSimulatorOptions Options(const SimNoiseOptions& noise,
                                        uint64_t seed) {
    SubmapSimulatorOptions options;
    options.noise = noise;
    options.seed = seed;
    return options;
  }
  Trajectory trajectory;
  SyntheticScene scene;
  SimSequence sequence;
  SubmapSimulator simulator;
};

double MedianPositive(const ImageF& image) {
  std::vector<float> values;
  for (Eigen::Index i = 0; i < image.size(); ++i) {
    if (image.data()[i] > 0) values.push_back(image.data()[i]);
  }
  std::nth_element(
      values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

TEST(SubmapSimulatorTest, MotionKeyframesFollowTheThresholds) {
  const Fixture f(SimNoiseOptions::None());
  const std::vector<int>& keyframes = f.simulator.keyframes();
  ASSERT_GT(keyframes.size(), 40u);
  EXPECT_EQ(keyframes.front(), 0);
  const MotionKeyframeOptions motion;
  for (size_t k = 0; k + 1 < keyframes.size(); ++k) {
    const Rigid3d& a = f.trajectory.world_from_cam[keyframes[k]];
    for (int i = keyframes[k] + 1; i <= keyframes[k + 1]; ++i) {
      const Rigid3d& b = f.trajectory.world_from_cam[i];
      const double moved = (b.translation() - a.translation()).norm();
      const double turned =
          Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() *
          180.0 / M_PI;
      const bool over =
          moved > motion.min_translation_m || turned > motion.min_rotation_deg;
      // Only the next keyframe is over a threshold.
      EXPECT_EQ(over, i == keyframes[k + 1]) << i;
    }
  }
}

// Smallest over largest principal standard deviation of the points.
double Planarity(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= points.size();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) {
    covariance += (p - mean) * (p - mean).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  return std::sqrt(solver.eigenvalues()(0) / solver.eigenvalues()(2));
}

// The furnished room gives every keyframe a non-planar view, so that
// sl4-points is well posed on it (acceptance 2 of issue 3).
TEST(SubmapSimulatorTest, RoomViewsAreNeverPlanar) {
  const Fixture f(SimNoiseOptions::None());
  double worst = 1.0;
  for (int keyframe : f.simulator.keyframes()) {
    worst = std::min(worst, Planarity(f.sequence.TruePointsInCamera(keyframe, 8)));
  }
  EXPECT_GT(worst, 0.03);
}

TEST(SubmapSimulatorTest, SubmapsShareTheirOverlapFrame) {
  const Fixture f(SimNoiseOptions::None());
  const auto& submaps = f.simulator.submaps();
  ASSERT_GE(submaps.size(), 4u);
  std::vector<int> seen(f.simulator.keyframes().size(), 0);
  for (size_t s = 0; s < submaps.size(); ++s) {
    if (s + 1 < submaps.size()) {
      EXPECT_EQ(submaps[s].size(), 17u);
      EXPECT_EQ(submaps[s].back(), submaps[s + 1].front());
    }
    for (size_t i = 1; i < submaps[s].size(); ++i) {
      EXPECT_EQ(submaps[s][i], submaps[s][i - 1] + 1);
    }
    for (int k : submaps[s]) ++seen[k];
  }
  EXPECT_EQ(submaps.back().back(),
            static_cast<int>(f.simulator.keyframes().size()) - 1);
  for (size_t k = 0; k < seen.size(); ++k) {
    const bool overlap = std::any_of(
        submaps.begin() + 1, submaps.end(), [&](const std::vector<int>& s) {
          return s.front() == static_cast<int>(k);
        });
    EXPECT_EQ(seen[k], overlap ? 2 : 1) << k;
  }
}

// Noise none: every prediction is the ground truth in the submap's own frame
// (frame 0 = identity) and scale (metres_per_unit = median depth of frame 0).
TEST(SubmapSimulatorTest, NoiseFreePredictionsAreTheGroundTruth) {
  const Fixture f(SimNoiseOptions::None());
  const Eigen::Matrix3d& k = f.sequence.grid_intrinsics();
  for (int s : {0, 2}) {
    const SubmapPrediction prediction = f.simulator.MakeSubmap(s);
    ASSERT_EQ(prediction.frames.size(), f.simulator.submaps()[s].size());
    EXPECT_EQ(prediction.submap_index, s);
    EXPECT_FALSE(prediction.is_loop_closure);
    const int first = f.simulator.keyframes()[f.simulator.submaps()[s][0]];
    const Rigid3d& world_from_first = f.trajectory.world_from_cam[first];
    const double unit =
        MedianPositive(f.scene.RenderDepth(world_from_first, k, 518, 392));
    EXPECT_NEAR(f.simulator.Truth(s).metres_per_unit, unit, 1e-6 * unit);
    EXPECT_TRUE(prediction.frames[0].cam_from_world.matrix().isIdentity(0.0));
    for (size_t j = 0; j < prediction.frames.size(); ++j) {
      const FramePrediction& frame = prediction.frames[j];
      const int index = f.simulator.keyframes()[f.simulator.submaps()[s][j]];
      EXPECT_EQ(frame.keyframe_index, f.simulator.submaps()[s][j]);
      EXPECT_EQ(frame.timestamp_s, f.trajectory.timestamps_s[index]);
      EXPECT_EQ(frame.intrinsics, k);
      // E_j = T_j^-1 T_0 with the translation in submap units.
      Rigid3d expected =
          f.trajectory.world_from_cam[index].inverse() * world_from_first;
      expected.translation() /= unit;
      EXPECT_TRUE(frame.cam_from_world.isApprox(expected, 1e-9))
          << s << "," << j;
      // Depth: the ray-cast z-depth over the unit, independently of the
      // simulator: the world point of a pixel is where its ray hits.
      for (int v = 5; v < 392; v += 97) {
        for (int u = 7; u < 518; u += 101) {
          ASSERT_GT(frame.confidence(v, u), 1.0f);
          const Eigen::Vector3d point_in_cam =
              frame.depth(v, u) * (k.inverse() * Eigen::Vector3d(u, v, 1.0));
          const Eigen::Vector3d in_world =
              world_from_first *
              (unit * (frame.cam_from_world.inverse() * point_in_cam));
          const Eigen::Vector3d centre =
              f.trajectory.world_from_cam[index].translation();
          const double hit =
              f.scene.CastRay(centre, (in_world - centre).normalized());
          EXPECT_NEAR((in_world - centre).norm(), hit, 1e-5 * hit);
        }
      }
    }
  }
}

TEST(SubmapSimulatorTest, OverlapCopiesDifferOnlyByTheSubmapScale) {
  const Fixture f(SimNoiseOptions::None());
  const SubmapPrediction a = f.simulator.MakeSubmap(1);
  const SubmapPrediction b = f.simulator.MakeSubmap(2);
  const FramePrediction& last = a.frames.back();
  const FramePrediction& first = b.frames.front();
  EXPECT_EQ(last.keyframe_index, first.keyframe_index);
  EXPECT_EQ(last.image_name, first.image_name);
  const double ratio = f.simulator.Truth(2).metres_per_unit /
                       f.simulator.Truth(1).metres_per_unit;
  for (int v = 0; v < 392; v += 13) {
    for (int u = 0; u < 518; u += 17) {
      EXPECT_NEAR(
          last.depth(v, u), ratio * first.depth(v, u), 1e-6 * last.depth(v, u));
    }
  }
}

TEST(SubmapSimulatorTest, LoopsAreGroundTruthRevisits) {
  const Fixture f(SimNoiseOptions::None());
  const std::vector<SimLoop>& loops = f.simulator.loops();
  ASSERT_FALSE(loops.empty());
  const LoopSearchOptions search;
  const Eigen::Matrix3d& k = f.sequence.grid_intrinsics();
  for (size_t l = 0; l < loops.size(); ++l) {
    const SimLoop& loop = loops[l];
    EXPECT_LE(loop.retrieved_submap, loop.query_submap - 2);
    EXPECT_EQ(f.simulator.submaps()[loop.query_submap][loop.query_frame],
              loop.query_keyframe);
    EXPECT_EQ(
        f.simulator.submaps()[loop.retrieved_submap][loop.retrieved_frame],
        loop.retrieved_keyframe);
    const Rigid3d& q =
        f.trajectory
            .world_from_cam[f.simulator.keyframes()[loop.query_keyframe]];
    const Rigid3d& r =
        f.trajectory
            .world_from_cam[f.simulator.keyframes()[loop.retrieved_keyframe]];
    // Far apart in time (a lap later) but close in place and view.
    EXPECT_GT(std::abs(loop.query_keyframe - loop.retrieved_keyframe), 40);
    EXPECT_LE((q.translation() - r.translation()).norm(),
              search.max_distance_m);
    EXPECT_LE(std::acos(q.linear().col(2).dot(r.linear().col(2))) * 180 / M_PI,
              search.max_angle_deg + 1e-9);
    // What the query sees at its principal point is in the retrieved view.
    const double hit = f.scene.CastRay(q.translation(), q.linear().col(2));
    const Eigen::Vector3d in_r =
        r.inverse() * (q.translation() + hit * q.linear().col(2));
    const Eigen::Vector3d pixel = k * (in_r / in_r.z());
    EXPECT_GT(in_r.z(), 0.0);
    EXPECT_GE(pixel.x(), 0.0);
    EXPECT_LE(pixel.x(), 518.0);
    // The 2-frame prediction: [query, retrieved], frame 0 = identity, the
    // true relative pose in the pair's own scale.
    const SubmapPrediction pair =
        f.simulator.MakeLoopSubmap(static_cast<int>(l));
    ASSERT_EQ(pair.frames.size(), 2u);
    EXPECT_TRUE(pair.is_loop_closure);
    EXPECT_EQ(pair.submap_index,
              f.simulator.num_submaps() + static_cast<int>(l));
    EXPECT_EQ(pair.frames[0].keyframe_index, loop.query_keyframe);
    EXPECT_EQ(pair.frames[1].keyframe_index, loop.retrieved_keyframe);
    Rigid3d expected = r.inverse() * q;
    expected.translation() /=
        f.simulator.LoopTruth(static_cast<int>(l)).metres_per_unit;
    EXPECT_TRUE(pair.frames[1].cam_from_world.isApprox(expected, 1e-9));
  }
  // The first lap has no revisit: no loop before the trajectory comes back
  // to within max_distance_m of its start.
  for (const SimLoop& loop : loops) {
    const double theta = f.simulator.keyframes()[loop.query_keyframe] * 2.0;
    EXPECT_GT(theta, 360.0 - 50.0);
  }
  EXPECT_EQ(f.simulator.LoopsOfSubmap(loops.front().query_submap).front(), 0);
}

TEST(SubmapSimulatorTest, DeterministicPerSeedAndFramesRebuildAlone) {
  const Fixture a(SimNoiseOptions::Vggt(), 3);
  const Fixture b(SimNoiseOptions::Vggt(), 3);
  const Fixture c(SimNoiseOptions::Vggt(), 4);
  const SubmapPrediction pa = a.simulator.MakeSubmap(1);
  const SubmapPrediction pb = b.simulator.MakeSubmap(1);
  const SubmapPrediction pc = c.simulator.MakeSubmap(1);
  for (size_t j = 0; j < pa.frames.size(); j += 5) {
    EXPECT_EQ(pa.frames[j].cam_from_world.matrix(),
              pb.frames[j].cam_from_world.matrix());
    EXPECT_EQ(pa.frames[j].intrinsics, pb.frames[j].intrinsics);
    EXPECT_EQ(pa.frames[j].depth, pb.frames[j].depth);
    EXPECT_EQ(pa.frames[j].confidence, pb.frames[j].confidence);
    EXPECT_NE(pa.frames[j].depth, pc.frames[j].depth);
    const FramePrediction alone = a.simulator.MakeFrame(1, static_cast<int>(j));
    EXPECT_EQ(alone.cam_from_world.matrix(),
              pa.frames[j].cam_from_world.matrix());
    EXPECT_EQ(alone.depth, pa.frames[j].depth);
    EXPECT_EQ(alone.keyframe_index, pa.frames[j].keyframe_index);
  }
}

// The vggt preset's errors have the documented sizes.
TEST(SubmapSimulatorTest, VggtNoiseHasTheDocumentedMagnitudes) {
  const SimNoiseOptions noise = SimNoiseOptions::Vggt();
  const Fixture f(noise, 11);
  const Eigen::Matrix3d& k = f.sequence.grid_intrinsics();
  std::vector<double> focal_log_errors, depth_log_errors;
  int outliers = 0, pixels = 0;
  for (int s = 0; s < f.simulator.num_submaps(); ++s) {
    const SubmapPrediction prediction = f.simulator.MakeSubmap(s);
    const SimSubmapTruth truth = f.simulator.Truth(s);
    focal_log_errors.push_back(std::log(truth.focal_factor_x));
    const FramePrediction& first = prediction.frames[0];
    EXPECT_TRUE(first.cam_from_world.matrix().isIdentity(0.0));
    // Frame 0 reports the distorted focal length a_x f_x (times the jitter).
    EXPECT_NEAR(
        std::log(first.intrinsics(0, 0) / (truth.focal_factor_x * k(0, 0))),
        0.0,
        5 * noise.focal_frame_log_sigma);
    EXPECT_EQ(first.intrinsics(0, 2), 259.0);
    // Depth of frame 0: true depth / unit times the per-pixel error.
    const ImageF true_depth = f.sequence.TrueDepth(
        f.simulator.keyframes()[f.simulator.submaps()[s][0]]);
    for (int v = 0; v < 392; v += 11) {
      for (int u = 0; u < 518; u += 11) {
        const double e = std::log(first.depth(v, u) * truth.metres_per_unit /
                                  true_depth(v, u));
        depth_log_errors.push_back(e);
        ++pixels;
        if (std::abs(e) > 0.12) ++outliers;
      }
    }
    // Pose drift grows along the submap but stays a few degrees at most.
    const FramePrediction& last = prediction.frames.back();
    const int index = f.simulator.keyframes()[f.simulator.submaps()[s].back()];
    const Rigid3d true_cam_from_first =
        f.trajectory.world_from_cam[index].inverse() *
        f.trajectory.world_from_cam
            [f.simulator.keyframes()[f.simulator.submaps()[s][0]]];
    const double angle =
        Eigen::AngleAxisd(last.cam_from_world.linear().transpose() *
                          true_cam_from_first.linear())
            .angle() *
        180 / M_PI;
    EXPECT_LT(angle, 6.0);
  }
  // Depth errors: log-std about sqrt(0.01^2 + 0.02^2 + 0.02^2) = 0.03, with
  // ~2 % outliers beyond 4 sigma.
  double mean = 0, square = 0;
  for (double e : depth_log_errors) mean += e;
  mean /= depth_log_errors.size();
  for (double e : depth_log_errors) square += (e - mean) * (e - mean);
  const double std = std::sqrt(square / depth_log_errors.size());
  EXPECT_GT(std, 0.015);
  EXPECT_LT(std, 0.07);
  EXPECT_GT(outliers, pixels * 0.003);
  EXPECT_LT(outliers, pixels * 0.03);
}

// With only the calibration distortion, the two copies of an overlap frame
// relate by the calibration-and-scale map of METHOD.md §4: the paper's
// assumption holds in the simulated data up to VGGT's camera model (no skew,
// centred principal point).
TEST(SubmapSimulatorTest, OverlapCopiesRelateByCalibrationAndScale) {
  SimNoiseOptions noise;
  noise.preset = "custom";
  noise.focal_log_sigma = 0.05;
  noise.focal_aspect_log_sigma = 0.02;
  const Fixture f(noise, 5);
  for (int s = 0; s + 1 < f.simulator.num_submaps(); ++s) {
    const SubmapPrediction a = f.simulator.MakeSubmap(s);
    const FramePrediction p = a.frames.back();
    const FramePrediction c = f.simulator.MakeFrame(s + 1, 0);
    const Eigen::Matrix3d kp_inv_kc = p.intrinsics.inverse() * c.intrinsics;
    std::vector<double> ratios;
    double worst = 0.0;
    for (int v = 10; v < 392; v += 40) {
      for (int u = 10; u < 518; u += 40) {
        const Eigen::Vector3d xp =
            p.depth(v, u) * (p.intrinsics.inverse() * Eigen::Vector3d(u, v, 1));
        const Eigen::Vector3d xc =
            c.depth(v, u) * (c.intrinsics.inverse() * Eigen::Vector3d(u, v, 1));
        const Eigen::Vector3d mapped = kp_inv_kc * xc;
        ratios.push_back(xp.norm() / mapped.norm());
        worst = std::max(worst, (xp.normalized() - mapped.normalized()).norm());
      }
    }
    // Directions agree exactly (same pixel) ...
    EXPECT_LT(worst, 1e-6);
    // ... and the scale is one number for the whole frame, within the model
    // error of dropping skew and principal-point shift (< 1 % here).
    const auto [lo, hi] = std::minmax_element(ratios.begin(), ratios.end());
    EXPECT_LT(*hi / *lo, 1.01) << s;
  }
}

TEST(SubmapSimulatorTest, RejectsTooFewKeyframesAndImpossibleRules) {
  Trajectory still;
  for (int i = 0; i < 10; ++i) {
    still.timestamps_s.push_back(i);
    still.world_from_cam.push_back(Rigid3d::Identity());
  }
  SyntheticScene scene = MakeRoomAroundTrajectory(still.world_from_cam);
  const SimSequence sequence = SimSequence::FromTrajectory(
      still, scene, TumDefaultIntrinsics(), 640, 480);
  try {
    SubmapSimulator simulator(sequence, SubmapSimulatorOptions());
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("at least 2"), std::string::npos)
        << error.what();
  }
  SubmapSimulatorOptions options;
  options.keyframe_rule = KeyframeRule::kDisparity;
  EXPECT_THROW(SubmapSimulator(sequence, options), InputError);
  options.keyframe_rule = KeyframeRule::kAll;
  options.submap_size = 0;
  EXPECT_THROW(SubmapSimulator(sequence, options), InputError);
  options.submap_size = 4;
  const SubmapSimulator all(sequence, options);
  EXPECT_EQ(all.keyframes().size(), 10u);
  EXPECT_EQ(all.num_submaps(), 3);  // 0-4, 4-8, 8-9
  EXPECT_EQ(all.submaps().back().size(), 2u);
}

TEST(SubmapSimulatorTest, SevenScenesUsesDisparityKeyframesAndRealDepth) {
  const SimSequence sequence = SimSequence::FromDataset(
      testing::SharedPath("data/sevenscenes_redkitchen"),
      DatasetFormat::kSevenScenes);
  SubmapSimulatorOptions options;
  options.submap_size = 4;
  options.with_rgb = true;
  const SubmapSimulator simulator(sequence, options);
  ASSERT_GE(simulator.keyframes().size(), 3u);
  EXPECT_EQ(simulator.keyframes().front(), 0);
  const SubmapPrediction prediction = simulator.MakeSubmap(0);
  const FramePrediction& frame = prediction.frames[1];
  EXPECT_EQ(frame.rgb.size(), 518u * 392u * 3u);
  const ImageF truth = sequence.TrueDepth(simulator.keyframes()[1]);
  const double unit = simulator.Truth(0).metres_per_unit;
  int valid = 0;
  for (int v = 0; v < 392; ++v) {
    for (int u = 0; u < 518; ++u) {
      if (truth(v, u) > 0) {
        ++valid;
        EXPECT_NEAR(frame.depth(v, u) * unit, truth(v, u), 1e-5 * truth(v, u));
        EXPECT_GT(frame.confidence(v, u), 1.0f);
      } else {
        EXPECT_EQ(frame.confidence(v, u), 1.0f);
      }
    }
  }
  EXPECT_GT(valid, 518 * 392 / 2);
}

}  // namespace
}  // namespace vggt_slam
