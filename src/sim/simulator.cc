#include "vggt_slam/sim/simulator.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "vggt_slam/geometry/projective.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/statistics.h"

namespace vggt_slam {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// Random stream kinds: the draws of a submap and those of each of its frames
// come from separate streams, so a frame can be rebuilt alone.
constexpr uint64_t kRegularSubmap = 0;
constexpr uint64_t kLoopSubmap = 1;
constexpr uint64_t kExternalSubmap = 2;
constexpr uint64_t kSubmapLevel = 0xffffffffu;

std::mt19937_64 MakeStream(uint64_t seed,
                           uint64_t kind,
                           uint64_t index,
                           uint64_t frame) {
  std::seed_seq sequence{static_cast<uint32_t>(seed),
                         static_cast<uint32_t>(seed >> 32),
                         static_cast<uint32_t>(kind),
                         static_cast<uint32_t>(index),
                         static_cast<uint32_t>(frame)};
  return std::mt19937_64(sequence);
}

double MedianValidDepth(const ImageF& depth) {
  std::vector<double> valid;
  valid.reserve(depth.size());
  for (Eigen::Index i = 0; i < depth.size(); ++i) {
    if (depth.data()[i] > 0.0f) valid.push_back(depth.data()[i]);
  }
  return valid.empty() ? 0.0 : Median(std::move(valid));
}

Rigid3d RandomStep(std::mt19937_64& rng,
                   double rotation_sigma_rad,
                   double translation_sigma) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d omega;
  Eigen::Vector3d tau;
  for (int i = 0; i < 3; ++i) omega[i] = rotation_sigma_rad * normal(rng);
  for (int i = 0; i < 3; ++i) tau[i] = translation_sigma * normal(rng);
  Rigid3d step = Rigid3d::Identity();
  const double angle = omega.norm();
  if (angle > 0.0) {
    step.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  }
  step.translation() = tau;
  return step;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() / kDegToRad;
}

// Fraction of `points_in_a` (camera a) that fall inside camera b's image.
double ViewOverlap(const std::vector<Eigen::Vector3d>& points_in_a,
                   const Rigid3d& world_from_a,
                   const Rigid3d& world_from_b,
                   const Eigen::Matrix3d& intrinsics,
                   int width,
                   int height) {
  if (points_in_a.empty()) return 0.0;
  const Rigid3d b_from_a = world_from_b.inverse() * world_from_a;
  int inside = 0;
  for (const Eigen::Vector3d& point : points_in_a) {
    const Eigen::Vector3d in_b = b_from_a * point;
    if (in_b.z() <= 1e-3) continue;
    const Eigen::Vector3d pixel = intrinsics * (in_b / in_b.z());
    if (pixel.x() >= -0.5 && pixel.x() <= width - 0.5 && pixel.y() >= -0.5 &&
        pixel.y() <= height - 0.5) {
      ++inside;
    }
  }
  return static_cast<double>(inside) / points_in_a.size();
}

}  // namespace

const char* KeyframeRuleName(KeyframeRule rule) {
  switch (rule) {
    case KeyframeRule::kAuto:
      return "auto";
    case KeyframeRule::kDisparity:
      return "disparity";
    case KeyframeRule::kMotion:
      return "motion";
    case KeyframeRule::kAll:
      return "all";
  }
  VGGT_SLAM_CHECK(false, "unhandled keyframe rule");
}

KeyframeRule ParseKeyframeRule(const std::string& name) {
  for (KeyframeRule rule : {KeyframeRule::kAuto,
                            KeyframeRule::kDisparity,
                            KeyframeRule::kMotion,
                            KeyframeRule::kAll}) {
    if (name == KeyframeRuleName(rule)) return rule;
  }
  VGGT_SLAM_THROW_INPUT("unknown keyframe rule '"
                        << name << "'; valid: auto, disparity, motion, all");
}

bool MotionKeyframeOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(min_translation_m > 0.0, min_translation_m, "> 0");
  VGGT_SLAM_CHECK_OPTION(min_rotation_deg > 0.0, min_rotation_deg, "> 0");
  return true;
}

bool LoopSearchOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      max_loops_per_submap >= 0, max_loops_per_submap, ">= 0");
  VGGT_SLAM_CHECK_OPTION(max_distance_m > 0.0, max_distance_m, "> 0");
  VGGT_SLAM_CHECK_OPTION(max_angle_deg > 0.0 && max_angle_deg <= 180.0,
                         max_angle_deg,
                         "in (0, 180]");
  VGGT_SLAM_CHECK_OPTION(min_view_overlap > 0.0 && min_view_overlap <= 1.0,
                         min_view_overlap,
                         "in (0, 1]");
  VGGT_SLAM_CHECK_OPTION(overlap_stride_px >= 1, overlap_stride_px, ">= 1");
  return true;
}

bool SubmapSimulatorOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(submap_size >= 1, submap_size, ">= 1");
  VGGT_SLAM_CHECK_NESTED_OPTIONS(motion);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(disparity);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(loops);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(noise);
  return true;
}

SubmapSimulator::SubmapSimulator(const SimSequence& sequence,
                                 const SubmapSimulatorOptions& options)
    : sequence_(sequence), options_(options) {
  std::string why;
  if (!options_.Check(&why))
    VGGT_SLAM_THROW_INPUT("simulator options: " << why);
  SelectKeyframes();
  if (keyframes_.size() < 2) {
    VGGT_SLAM_THROW_INPUT("simulation: " << sequence_.size()
                                         << " frame(s) gave "
                                         << keyframes_.size()
                                         << " keyframe(s); at least 2 are "
                                            "needed (more motion, or a lower "
                                            "keyframe threshold)");
  }
  const int count = static_cast<int>(keyframes_.size());
  for (int start = 0; start < count - 1; start += options_.submap_size) {
    std::vector<int> submap;
    for (int k = start; k <= std::min(start + options_.submap_size, count - 1);
         ++k) {
      submap.push_back(k);
    }
    submaps_.push_back(submap);
  }
  FindLoops();
}

void SubmapSimulator::SelectKeyframes() {
  KeyframeRule rule = options_.keyframe_rule;
  if (rule == KeyframeRule::kAuto) {
    rule = sequence_.has_images() ? KeyframeRule::kDisparity
                                  : KeyframeRule::kMotion;
  }
  if (rule == KeyframeRule::kDisparity && !sequence_.has_images()) {
    VGGT_SLAM_THROW_INPUT(
        "simulation: the disparity keyframe rule needs images; this "
        "sequence has poses only (use the motion rule)");
  }
  const int count = static_cast<int>(sequence_.size());
  if (rule == KeyframeRule::kAll) {
    for (int i = 0; i < count; ++i) keyframes_.push_back(i);
    return;
  }
  if (rule == KeyframeRule::kMotion) {
    keyframes_.push_back(0);
    for (int i = 1; i < count; ++i) {
      const Rigid3d& last = sequence_.frame(keyframes_.back()).world_from_cam;
      const Rigid3d& now = sequence_.frame(i).world_from_cam;
      const double moved = (now.translation() - last.translation()).norm();
      const double turned = RotationAngleDeg(last.linear(), now.linear());
      if (moved > options_.motion.min_translation_m ||
          turned > options_.motion.min_rotation_deg) {
        keyframes_.push_back(i);
      }
    }
    return;
  }
  KeyframeSelector selector(options_.disparity);
  for (int i = 0; i < count; ++i) {
    const std::string path = sequence_.frame(i).image_path.string();
    const cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) {
      VGGT_SLAM_THROW_INPUT(path << ": cannot be read as an image");
    }
    try {
      if (selector.Process(gray).is_keyframe) keyframes_.push_back(i);
    } catch (const InputError& error) {
      VGGT_SLAM_THROW_INPUT(path << ": " << error.what());
    }
  }
}

void SubmapSimulator::FindLoops() {
  const LoopSearchOptions& search = options_.loops;
  if (search.max_loops_per_submap == 0 || submaps_.size() < 3) return;
  // Earliest (submap, frame) of every keyframe.
  std::vector<std::pair<int, int>> first_node(keyframes_.size(), {-1, -1});
  for (int s = static_cast<int>(submaps_.size()) - 1; s >= 0; --s) {
    for (int f = 0; f < static_cast<int>(submaps_[s].size()); ++f) {
      first_node[submaps_[s][f]] = {s, f};
    }
  }
  std::vector<std::vector<Eigen::Vector3d>> points(keyframes_.size());
  const auto points_of =
      [&](int keyframe) -> const std::vector<Eigen::Vector3d>& {
    if (points[keyframe].empty()) {
      points[keyframe] = sequence_.TruePointsInCamera(keyframes_[keyframe],
                                                      search.overlap_stride_px);
    }
    return points[keyframe];
  };
  const Eigen::Matrix3d& intrinsics = sequence_.grid_intrinsics();
  const int width = sequence_.grid().width;
  const int height = sequence_.grid().height;
  for (int s = 2; s < static_cast<int>(submaps_.size()); ++s) {
    std::vector<SimLoop> candidates;
    // Everything before the previous submap's first keyframe is eligible.
    const int last_eligible = submaps_[s - 1].front() - 1;
    for (int f = 1; f < static_cast<int>(submaps_[s].size()); ++f) {
      const int query = submaps_[s][f];
      const Rigid3d& world_from_query =
          sequence_.frame(keyframes_[query]).world_from_cam;
      for (int retrieved = 0; retrieved <= last_eligible; ++retrieved) {
        const Rigid3d& world_from_retrieved =
            sequence_.frame(keyframes_[retrieved]).world_from_cam;
        const double distance = (world_from_query.translation() -
                                 world_from_retrieved.translation())
                                    .norm();
        const double angle =
            std::acos(std::clamp(world_from_query.linear().col(2).dot(
                                     world_from_retrieved.linear().col(2)),
                                 -1.0,
                                 1.0)) /
            kDegToRad;
        if (distance > search.max_distance_m || angle > search.max_angle_deg) {
          continue;
        }
        const double overlap = std::min(ViewOverlap(points_of(query),
                                                    world_from_query,
                                                    world_from_retrieved,
                                                    intrinsics,
                                                    width,
                                                    height),
                                        ViewOverlap(points_of(retrieved),
                                                    world_from_retrieved,
                                                    world_from_query,
                                                    intrinsics,
                                                    width,
                                                    height));
        if (overlap < search.min_view_overlap) continue;
        SimLoop loop;
        loop.query_submap = s;
        loop.query_frame = f;
        loop.query_keyframe = query;
        loop.retrieved_submap = first_node[retrieved].first;
        loop.retrieved_frame = first_node[retrieved].second;
        loop.retrieved_keyframe = retrieved;
        loop.distance_m = distance;
        loop.angle_deg = angle;
        loop.view_overlap = overlap;
        candidates.push_back(loop);
      }
    }
    std::stable_sort(candidates.begin(),
                     candidates.end(),
                     [](const SimLoop& a, const SimLoop& b) {
                       if (a.view_overlap != b.view_overlap) {
                         return a.view_overlap > b.view_overlap;
                       }
                       return a.distance_m < b.distance_m;
                     });
    const size_t keep = std::min(
        candidates.size(), static_cast<size_t>(search.max_loops_per_submap));
    loops_.insert(loops_.end(), candidates.begin(), candidates.begin() + keep);
  }
}

std::vector<int> SubmapSimulator::LoopsOfSubmap(int submap) const {
  std::vector<int> result;
  for (size_t i = 0; i < loops_.size(); ++i) {
    if (loops_[i].query_submap == submap) result.push_back(static_cast<int>(i));
  }
  return result;
}

SubmapSimulator::SubmapDraw SubmapSimulator::DrawSubmap(
    uint64_t stream,
    const std::vector<int>& frames,
    const ImageF& first_true_depth) const {
  // `stream` packs (kind, index); see MakeSubmap / MakeLoopSubmap.
  const SimNoiseOptions& noise = options_.noise;
  std::mt19937_64 rng = MakeStream(
      options_.seed, stream >> 32, stream & 0xffffffffu, kSubmapLevel);
  std::normal_distribution<double> normal(0.0, 1.0);
  SubmapDraw draw;
  const double median_m = MedianValidDepth(first_true_depth);
  if (!(median_m > 0.0)) {
    VGGT_SLAM_THROW_INPUT("simulation: frame '"
                          << sequence_.frame(frames[0]).name
                          << "' (first frame of a submap) has no valid depth, "
                             "so the submap has no scale");
  }
  draw.metres_per_unit =
      median_m * std::exp(noise.scale_log_sigma * normal(rng));
  const double g = noise.focal_log_sigma * normal(rng);
  const double h = noise.focal_aspect_log_sigma * normal(rng);
  draw.focal_factor = Eigen::Vector2d(std::exp(g + h / 2), std::exp(g - h / 2));
  draw.drift.assign(frames.size(), Rigid3d::Identity());
  for (size_t j = 1; j < frames.size(); ++j) {
    draw.drift[j] = RandomStep(rng,
                               noise.rotation_step_sigma_deg * kDegToRad,
                               noise.translation_step_sigma) *
                    draw.drift[j - 1];
  }
  return draw;
}

FramePrediction SubmapSimulator::BuildFrame(uint64_t stream,
                                            const std::vector<int>& frames,
                                            const SubmapDraw& draw,
                                            int frame,
                                            const ImageF& true_depth) const {
  const SimNoiseOptions& noise = options_.noise;
  const SimFrame& truth = sequence_.frame(frames[frame]);
  const Eigen::Matrix3d& true_k = sequence_.grid_intrinsics();
  const int width = sequence_.grid().width;
  const int height = sequence_.grid().height;

  // True motion relative to the submap's frame 0 (metres).
  // (Exactly the identity for frame 0, as VGGT defines it.)
  const Rigid3d cam_from_first =
      frame == 0 ? Rigid3d::Identity()
                 : Rigid3d(truth.world_from_cam.inverse() *
                           sequence_.frame(frames[0]).world_from_cam);
  // The submap sees the world distorted by G = diag(1/a_x, 1/a_y, 1) in frame
  // 0's camera; its camera j is then K R_j G^-1 = lambda K'' R' (noise.h).
  const Eigen::Vector3d g_diag(
      1.0 / draw.focal_factor.x(), 1.0 / draw.focal_factor.y(), 1.0);
  const Eigen::Matrix3d g_inverse = g_diag.cwiseInverse().asDiagonal();
  Eigen::Matrix3d upper = true_k * g_inverse;
  Eigen::Matrix3d distorted_rotation = cam_from_first.linear();
  if (frame > 0 && g_diag != Eigen::Vector3d::Ones()) {
    RqDecomposition(
        true_k * cam_from_first.linear() * g_inverse,
        &upper,
        &distorted_rotation,
        "simulated camera of sequence frame " + std::to_string(frames[frame]));
  }
  // Without distortion (and for frame 0) this is exact: K'' = K G^-1, R' = R.
  const double lambda = upper(2, 2);
  upper /= lambda;
  const Eigen::Vector3d centre_in_first =
      -cam_from_first.linear().transpose() * cam_from_first.translation();
  Rigid3d ideal = Rigid3d::Identity();
  ideal.linear() = distorted_rotation;
  ideal.translation() = -distorted_rotation *
                        (g_diag.asDiagonal() * centre_in_first) /
                        draw.metres_per_unit;

  std::mt19937_64 rng = MakeStream(options_.seed,
                                   stream >> 32,
                                   stream & 0xffffffffu,
                                   static_cast<uint64_t>(frame));
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  FramePrediction prediction;
  prediction.image_name = truth.name;
  prediction.timestamp_s = truth.timestamp_s;
  prediction.cam_from_world = draw.drift[frame] * ideal;
  // VGGT's camera model: zero skew, principal point at the grid centre.
  prediction.intrinsics = Eigen::Matrix3d::Identity();
  prediction.intrinsics(0, 0) =
      upper(0, 0) * std::exp(noise.focal_frame_log_sigma * normal(rng));
  prediction.intrinsics(1, 1) =
      upper(1, 1) * std::exp(noise.focal_frame_log_sigma * normal(rng));
  prediction.intrinsics(0, 2) = width / 2.0;
  prediction.intrinsics(1, 2) = height / 2.0;

  const double median_m = MedianValidDepth(true_depth);
  const double unit = 1.0 / (lambda * draw.metres_per_unit);
  const double bias = noise.depth_frame_log_sigma * normal(rng);
  // Smooth field: control values on a (cells_x + 1) x (cells_y + 1) lattice.
  const int nodes_x = noise.depth_field_cells_x + 1;
  const int nodes_y = noise.depth_field_cells_y + 1;
  std::vector<double> field(static_cast<size_t>(nodes_x) * nodes_y);
  for (double& value : field)
    value = noise.depth_smooth_log_sigma * normal(rng);
  const bool noisy_pixels =
      noise.depth_pixel_log_sigma > 0.0 || noise.depth_outlier_fraction > 0.0;

  prediction.depth.resize(height, width);
  prediction.confidence.resize(height, width);
  for (int v = 0; v < height; ++v) {
    const double fy = (v + 0.5) / height * noise.depth_field_cells_y;
    const int y0 = std::min(static_cast<int>(fy), nodes_y - 2);
    const double ay = fy - y0;
    for (int u = 0; u < width; ++u) {
      const double fx = (u + 0.5) / width * noise.depth_field_cells_x;
      const int x0 = std::min(static_cast<int>(fx), nodes_x - 2);
      const double ax = fx - x0;
      const auto node = [&](int x, int y) { return field[y * nodes_x + x]; };
      const double smooth =
          (1 - ay) * ((1 - ax) * node(x0, y0) + ax * node(x0 + 1, y0)) +
          ay * ((1 - ax) * node(x0, y0 + 1) + ax * node(x0 + 1, y0 + 1));
      double pixel_error = 0.0;
      if (noisy_pixels) {
        const double is_outlier = uniform(rng);
        const double white = normal(rng);
        const double outlier = uniform(rng);
        pixel_error = is_outlier < noise.depth_outlier_fraction
                          ? noise.depth_outlier_log_range * (2 * outlier - 1)
                          : noise.depth_pixel_log_sigma * white;
      }
      const double true_m = true_depth(v, u);
      if (!(true_m > 0.0)) {
        // VGGT always predicts some depth; without a true one we fill the
        // frame's median and give the lowest confidence.
        prediction.depth(v, u) = static_cast<float>(
            (median_m > 0.0 ? median_m : draw.metres_per_unit * lambda) * unit);
        prediction.confidence(v, u) = 1.0f;
        continue;
      }
      prediction.depth(v, u) = static_cast<float>(
          true_m * unit * std::exp(bias + smooth + pixel_error));
      const double nearness = std::min(
          1.0,
          noise.confidence_depth_exponent == 1.0
              ? median_m / true_m  // the default; pow() is slow per pixel
              : std::pow(median_m / true_m, noise.confidence_depth_exponent));
      prediction.confidence(v, u) = static_cast<float>(
          1.0 + noise.confidence_peak * nearness *
                    std::exp(-std::abs(pixel_error) /
                             noise.confidence_error_log_scale));
    }
  }
  if (options_.with_rgb) prediction.rgb = sequence_.GridRgb(frames[frame]);
  return prediction;
}

SubmapSimulator::Plan SubmapSimulator::RegularPlan(int submap) const {
  VGGT_SLAM_CHECK(submap >= 0 && submap < num_submaps(),
                  "bad submap " << submap);
  Plan plan;
  plan.stream = (kRegularSubmap << 32) | static_cast<uint64_t>(submap);
  plan.keyframes = submaps_[submap];
  for (int keyframe : plan.keyframes)
    plan.frames.push_back(keyframes_[keyframe]);
  return plan;
}

SubmapSimulator::Plan SubmapSimulator::LoopPlan(int loop) const {
  VGGT_SLAM_CHECK(loop >= 0 && loop < static_cast<int>(loops_.size()),
                  "bad loop " << loop);
  Plan plan;
  plan.stream = (kLoopSubmap << 32) | static_cast<uint64_t>(loop);
  plan.keyframes = {loops_[loop].query_keyframe,
                    loops_[loop].retrieved_keyframe};
  for (int keyframe : plan.keyframes)
    plan.frames.push_back(keyframes_[keyframe]);
  return plan;
}

std::vector<FramePrediction> SubmapSimulator::BuildFrames(
    const Plan& plan, int only_frame) const {
  const ImageF first_depth = sequence_.TrueDepth(plan.frames[0]);
  const SubmapDraw draw = DrawSubmap(plan.stream, plan.frames, first_depth);
  std::vector<FramePrediction> frames;
  for (int f = 0; f < static_cast<int>(plan.frames.size()); ++f) {
    if (only_frame >= 0 && f != only_frame) continue;
    frames.push_back(
        BuildFrame(plan.stream,
                   plan.frames,
                   draw,
                   f,
                   f == 0 ? first_depth : sequence_.TrueDepth(plan.frames[f])));
    frames.back().keyframe_index = plan.keyframes[f];
  }
  return frames;
}

SubmapPrediction SubmapSimulator::MakeSubmap(int submap) const {
  SubmapPrediction prediction;
  prediction.submap_index = submap;
  prediction.frames = BuildFrames(RegularPlan(submap), -1);
  return prediction;
}

FramePrediction SubmapSimulator::MakeFrame(int submap, int frame) const {
  const Plan plan = RegularPlan(submap);
  VGGT_SLAM_CHECK(frame >= 0 && frame < static_cast<int>(plan.frames.size()),
                  "bad frame " << frame);
  return BuildFrames(plan, frame).front();
}

SubmapPrediction SubmapSimulator::MakeLoopSubmap(int loop) const {
  SubmapPrediction prediction;
  prediction.submap_index = num_submaps() + loop;
  prediction.is_loop_closure = true;
  prediction.frames = BuildFrames(LoopPlan(loop), -1);
  return prediction;
}

SubmapPrediction SubmapSimulator::MakeExternalSubmap(
    const std::vector<int>& sequence_frames,
    const std::vector<int>& keyframe_indices,
    int stream_index) const {
  VGGT_SLAM_CHECK(!sequence_frames.empty() &&
                      sequence_frames.size() == keyframe_indices.size() &&
                      stream_index >= 0,
                  "bad external submap");
  for (int frame : sequence_frames) {
    VGGT_SLAM_CHECK(frame >= 0 && frame < static_cast<int>(sequence_.size()),
                    "bad sequence frame " << frame);
  }
  Plan plan;
  plan.stream = (kExternalSubmap << 32) | static_cast<uint64_t>(stream_index);
  plan.frames = sequence_frames;
  plan.keyframes = keyframe_indices;
  SubmapPrediction prediction;
  prediction.submap_index = stream_index;
  prediction.frames = BuildFrames(plan, -1);
  return prediction;
}

double SubmapSimulator::ViewOverlapOfFrames(int frame_a, int frame_b) const {
  const int stride = options_.loops.overlap_stride_px;
  const Rigid3d& world_from_a = sequence_.frame(frame_a).world_from_cam;
  const Rigid3d& world_from_b = sequence_.frame(frame_b).world_from_cam;
  const Eigen::Matrix3d& intrinsics = sequence_.grid_intrinsics();
  const int width = sequence_.grid().width;
  const int height = sequence_.grid().height;
  return std::min(ViewOverlap(sequence_.TruePointsInCamera(frame_a, stride),
                              world_from_a,
                              world_from_b,
                              intrinsics,
                              width,
                              height),
                  ViewOverlap(sequence_.TruePointsInCamera(frame_b, stride),
                              world_from_b,
                              world_from_a,
                              intrinsics,
                              width,
                              height));
}

SimSubmapTruth SubmapSimulator::TruthOf(const Plan& plan) const {
  const SubmapDraw draw =
      DrawSubmap(plan.stream, plan.frames, sequence_.TrueDepth(plan.frames[0]));
  return {draw.metres_per_unit, draw.focal_factor.x(), draw.focal_factor.y()};
}

SimSubmapTruth SubmapSimulator::Truth(int submap) const {
  return TruthOf(RegularPlan(submap));
}

SimSubmapTruth SubmapSimulator::LoopTruth(int loop) const {
  return TruthOf(LoopPlan(loop));
}

}  // namespace vggt_slam
