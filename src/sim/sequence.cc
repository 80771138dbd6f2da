#include "vggt_slam/sim/sequence.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/image.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

constexpr int kGridWidth = 518;
constexpr int kPatchSize = 14;
// Nearest-neighbour tolerances of the TUM association (see the header).
constexpr double kTumDepthMaxDiffS = 0.02;
constexpr double kTumPoseMaxDiffS = 0.01;
// Neighbouring depth pixels further apart than this (relative) are an edge.
constexpr double kDepthEdgeRatio = 1.02;

struct TimedFile {
  double timestamp_s = 0.0;
  std::string path;
};

// "timestamp path" lines of TUM's rgb.txt / depth.txt.
std::vector<TimedFile> ReadTumFileList(const fs::path& path) {
  RequireFile(path, "TUM file list");
  const std::vector<std::string> lines = ReadLines(path);
  std::vector<TimedFile> files;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = Trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const auto fields = SplitFields(line);
    const auto stamp =
        fields.size() == 2 ? ParseDouble(fields[0]) : std::nullopt;
    if (!stamp || !std::isfinite(*stamp)) {
      VGGT_SLAM_THROW_INPUT(
          path.string() << ":" << i + 1 << ": expected 'timestamp path', got '"
                        << line << "'");
    }
    files.push_back({*stamp, std::string(fields[1])});
  }
  std::stable_sort(
      files.begin(), files.end(), [](const TimedFile& a, const TimedFile& b) {
        return a.timestamp_s < b.timestamp_s;
      });
  return files;
}

// Index of the stamp in sorted `stamps` nearest to `t`, or -1 when the
// nearest is further than `max_diff_s`.
int NearestStamp(const std::vector<double>& stamps,
                 double t,
                 double max_diff_s) {
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  int best = -1;
  double best_diff = max_diff_s;
  for (auto candidate : {it - 1, it}) {
    if (candidate < stamps.begin() || candidate >= stamps.end()) continue;
    const double diff = std::abs(*candidate - t);
    if (diff <= best_diff) {
      best_diff = diff;
      best = static_cast<int>(candidate - stamps.begin());
    }
  }
  return best;
}

Eigen::Matrix3d ReadIntrinsicsFile(const fs::path& path) {
  const std::vector<std::string> lines = ReadLines(path);
  std::vector<double> values;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = Trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    for (const std::string_view field : SplitFields(line)) {
      const auto value = ParseDouble(field);
      if (!value || !std::isfinite(*value)) {
        VGGT_SLAM_THROW_INPUT(path.string() << ":" << i + 1 << ": '" << field
                                            << "' is not a finite number");
      }
      values.push_back(*value);
    }
  }
  if (values.size() != 9) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": expected a 3x3 matrix (9 numbers), found "
                          << values.size());
  }
  Eigen::Matrix3d intrinsics;
  for (int i = 0; i < 9; ++i) intrinsics(i / 3, i % 3) = values[i];
  if (!(intrinsics(0, 0) > 0.0 && intrinsics(1, 1) > 0.0) ||
      intrinsics.row(2) != Eigen::RowVector3d(0, 0, 1)) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": expected [fx 0 cx; 0 fy cy; 0 0 1] with "
                             "positive focal lengths");
  }
  return intrinsics;
}

cv::Size ImageSize(const fs::path& path) {
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    VGGT_SLAM_THROW_INPUT(path.string() << ": cannot be read as an image");
  }
  return image.size();
}

// 7-Scenes stores its rotations to ~7 digits, so they are only nearly
// orthonormal; the simulator needs exact rigid motions.
Rigid3d NearestRigid(const Rigid3d& pose) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      pose.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Rigid3d rigid = pose;
  rigid.linear() = svd.matrixU() * svd.matrixV().transpose();
  return rigid;
}

std::string SevenScenesStem(long long number) {
  char stem[32];
  std::snprintf(stem, sizeof(stem), "frame-%06lld", number);
  return stem;
}

}  // namespace

NetworkGrid NetworkGrid::ForImage(int image_width, int image_height) {
  if (image_width <= 0 || image_height <= 0) {
    VGGT_SLAM_THROW_INPUT("image size " << image_width << "x" << image_height
                                        << " must be positive");
  }
  NetworkGrid grid;
  grid.width = kGridWidth;
  const double resized_height = ResizedSideRoundedToMultiple(
      image_height, image_width, kGridWidth, kPatchSize);
  grid.scale_x = static_cast<double>(kGridWidth) / image_width;
  grid.scale_y = resized_height / image_height;
  grid.height = std::min(static_cast<int>(resized_height), kGridWidth);
  if (grid.height < kPatchSize) {
    VGGT_SLAM_THROW_INPUT("image size " << image_width << "x" << image_height
                                        << " is too wide for VGGT's grid");
  }
  return grid;
}

Eigen::Matrix3d GridIntrinsics(const Eigen::Matrix3d& image_intrinsics,
                               const NetworkGrid& grid) {
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();
  intrinsics(0, 0) = image_intrinsics(0, 0) * grid.scale_x;
  intrinsics(1, 1) = image_intrinsics(1, 1) * grid.scale_y;
  intrinsics(0, 2) = grid.width / 2.0;
  intrinsics(1, 2) = grid.height / 2.0;
  return intrinsics;
}

DatasetFormat ParseDatasetFormat(const std::string& name,
                                 const std::string& option) {
  const std::string lower = ToLower(name);
  if (lower == "7scenes") return DatasetFormat::kSevenScenes;
  if (lower == "tum") return DatasetFormat::kTum;
  VGGT_SLAM_THROW_INPUT(option << ": unknown dataset format '" << name
                               << "'; valid: 7scenes, tum");
}

const char* DatasetFormatName(DatasetFormat format) {
  return format == DatasetFormat::kSevenScenes ? "7scenes" : "tum";
}

Eigen::Matrix3d TumDefaultIntrinsics() {
  Eigen::Matrix3d intrinsics;
  intrinsics << 525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0;
  return intrinsics;
}

SimSequence SimSequence::FromTrajectory(const Trajectory& trajectory,
                                        const SyntheticScene& scene,
                                        const Eigen::Matrix3d& image_intrinsics,
                                        int image_width,
                                        int image_height) {
  if (trajectory.size() == 0) {
    VGGT_SLAM_THROW_INPUT("simulation: the trajectory has no poses");
  }
  SimSequence sequence;
  sequence.source_ = "trajectory";
  sequence.grid_ = NetworkGrid::ForImage(image_width, image_height);
  sequence.grid_intrinsics_ = GridIntrinsics(image_intrinsics, sequence.grid_);
  sequence.scene_ = std::make_shared<SyntheticScene>(scene);
  sequence.frames_.reserve(trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    SimFrame frame;
    frame.timestamp_s = trajectory.timestamps_s[i];
    char name[48];
    std::snprintf(name, sizeof(name), "%.6f.png", frame.timestamp_s);
    frame.name = name;
    frame.world_from_cam = trajectory.world_from_cam[i];
    sequence.frames_.push_back(frame);
  }
  return sequence;
}

SimSequence SimSequence::FromDataset(const fs::path& folder,
                                     DatasetFormat format) {
  if (!fs::is_directory(folder)) {
    VGGT_SLAM_THROW_INPUT(folder.string() << ": not a dataset folder");
  }
  SimSequence sequence;
  sequence.source_ = DatasetFormatName(format);
  sequence.has_images_ = true;
  Eigen::Matrix3d image_intrinsics;
  if (format == DatasetFormat::kSevenScenes) {
    const fs::path intrinsics_path = folder / "camera-intrinsics.txt";
    RequireFile(intrinsics_path, "7-Scenes intrinsics");
    image_intrinsics = ReadIntrinsicsFile(intrinsics_path);
    const Trajectory poses = ReadSevenScenesPoses(folder);
    sequence.depth_m_per_unit_ = 0.001;
    for (size_t i = 0; i < poses.size(); ++i) {
      const std::string stem =
          SevenScenesStem(static_cast<long long>(poses.timestamps_s[i]));
      SimFrame frame;
      frame.timestamp_s = poses.timestamps_s[i];
      frame.world_from_cam = NearestRigid(poses.world_from_cam[i]);
      for (const char* extension : {".color.jpg", ".color.png"}) {
        if (fs::exists(folder / (stem + extension))) {
          frame.name = stem + extension;
          break;
        }
      }
      frame.depth_path = folder / (stem + ".depth.png");
      if (frame.name.empty() || !fs::exists(frame.depth_path)) {
        VGGT_SLAM_THROW_INPUT(folder.string()
                              << ": " << stem
                              << ".pose.txt has no matching .color.jpg/.png "
                                 "and .depth.png");
      }
      frame.image_path = folder / frame.name;
      sequence.frames_.push_back(frame);
    }
  } else {
    const fs::path intrinsics_path = folder / "camera-intrinsics.txt";
    image_intrinsics = fs::exists(intrinsics_path)
                           ? ReadIntrinsicsFile(intrinsics_path)
                           : TumDefaultIntrinsics();
    sequence.depth_m_per_unit_ = 1.0 / 5000.0;
    const std::vector<TimedFile> rgb = ReadTumFileList(folder / "rgb.txt");
    const std::vector<TimedFile> depth = ReadTumFileList(folder / "depth.txt");
    const fs::path groundtruth_path = folder / "groundtruth.txt";
    RequireFile(groundtruth_path, "TUM ground truth");
    const Trajectory groundtruth = ReadTumTrajectory(groundtruth_path);
    std::vector<double> depth_stamps;
    for (const TimedFile& file : depth)
      depth_stamps.push_back(file.timestamp_s);
    for (const TimedFile& colour : rgb) {
      const int depth_index =
          NearestStamp(depth_stamps, colour.timestamp_s, kTumDepthMaxDiffS);
      const int pose_index = NearestStamp(
          groundtruth.timestamps_s, colour.timestamp_s, kTumPoseMaxDiffS);
      if (depth_index < 0 || pose_index < 0) {
        ++sequence.num_skipped_frames_;
        continue;
      }
      SimFrame frame;
      frame.timestamp_s = colour.timestamp_s;
      frame.name = colour.path;
      frame.world_from_cam = groundtruth.world_from_cam[pose_index];
      frame.image_path = folder / colour.path;
      frame.depth_path = folder / depth[depth_index].path;
      sequence.frames_.push_back(frame);
    }
  }
  if (sequence.frames_.empty()) {
    VGGT_SLAM_THROW_INPUT(folder.string()
                          << ": no frame with colour, depth and pose");
  }
  const cv::Size size = ImageSize(sequence.frames_.front().image_path);
  sequence.PrepareResampling(image_intrinsics, size.width, size.height);
  return sequence;
}

void SimSequence::PrepareResampling(const Eigen::Matrix3d& image_intrinsics,
                                    int image_width,
                                    int image_height) {
  grid_ = NetworkGrid::ForImage(image_width, image_height);
  grid_intrinsics_ = GridIntrinsics(image_intrinsics, grid_);
  image_width_ = image_width;
  image_height_ = image_height;
  // Grid pixel -> ray of the grid camera -> pixel of the image camera: the
  // same ray, so the true depth of the grid pixel is the image's depth there.
  const Eigen::Matrix3d image_from_grid =
      image_intrinsics * grid_intrinsics_.inverse();
  image_coordinates_.resize(2 * static_cast<size_t>(grid_.width) *
                            grid_.height);
  for (int v = 0; v < grid_.height; ++v) {
    for (int u = 0; u < grid_.width; ++u) {
      const Eigen::Vector3d p = image_from_grid * Eigen::Vector3d(u, v, 1.0);
      const size_t index = 2 * (static_cast<size_t>(v) * grid_.width + u);
      image_coordinates_[index] = static_cast<float>(p.x() / p.z());
      image_coordinates_[index + 1] = static_cast<float>(p.y() / p.z());
    }
  }
}

ImageF SimSequence::TrueDepth(size_t index) const {
  const SimFrame& frame = frames_.at(index);
  if (scene_ != nullptr) {
    return scene_->RenderDepth(
        frame.world_from_cam, grid_intrinsics_, grid_.width, grid_.height);
  }
  const cv::Mat raw =
      cv::imread(frame.depth_path.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty() || raw.type() != CV_16UC1) {
    VGGT_SLAM_THROW_INPUT(frame.depth_path.string()
                          << ": expected a 16-bit single-channel depth PNG");
  }
  if (raw.cols != image_width_ || raw.rows != image_height_) {
    VGGT_SLAM_THROW_INPUT(frame.depth_path.string()
                          << ": depth is " << raw.cols << "x" << raw.rows
                          << " but the colour images are " << image_width_
                          << "x" << image_height_);
  }
  const auto depth_at = [&](int x, int y) -> double {
    if (x < 0 || y < 0 || x >= raw.cols || y >= raw.rows) return 0.0;
    const uint16_t value = raw.at<uint16_t>(y, x);
    // 0 is "no reading" in both layouts; 65535 is 7-Scenes' invalid marker.
    if (value == 0 || value == 65535) return 0.0;
    return value * depth_m_per_unit_;
  };
  ImageF depth(grid_.height, grid_.width);
  for (int v = 0; v < grid_.height; ++v) {
    for (int u = 0; u < grid_.width; ++u) {
      const size_t at = 2 * (static_cast<size_t>(v) * grid_.width + u);
      const double x = image_coordinates_[at];
      const double y = image_coordinates_[at + 1];
      const int x0 = static_cast<int>(std::floor(x));
      const int y0 = static_cast<int>(std::floor(y));
      const double d00 = depth_at(x0, y0), d10 = depth_at(x0 + 1, y0);
      const double d01 = depth_at(x0, y0 + 1), d11 = depth_at(x0 + 1, y0 + 1);
      const double lo = std::min({d00, d10, d01, d11});
      const double hi = std::max({d00, d10, d01, d11});
      double value = 0.0;
      if (lo > 0.0 && hi <= lo * kDepthEdgeRatio) {
        const double ax = x - x0, ay = y - y0;
        value = (1 - ay) * ((1 - ax) * d00 + ax * d10) +
                ay * ((1 - ax) * d01 + ax * d11);
      } else {
        value = depth_at(static_cast<int>(std::lround(x)),
                         static_cast<int>(std::lround(y)));
      }
      depth(v, u) = static_cast<float>(value);
    }
  }
  return depth;
}

std::vector<Eigen::Vector3d> SimSequence::TruePointsInCamera(size_t index,
                                                             int stride) const {
  VGGT_SLAM_CHECK(stride >= 1, "stride must be >= 1");
  const Eigen::Matrix3d cam_from_pixel = grid_intrinsics_.inverse();
  std::vector<Eigen::Vector3d> points;
  const auto add = [&](int u, int v, double z) {
    if (z > 0.0)
      points.push_back(z * (cam_from_pixel * Eigen::Vector3d(u, v, 1.0)));
  };
  if (scene_ != nullptr) {
    const Rigid3d& world_from_cam = frames_.at(index).world_from_cam;
    for (int v = stride / 2; v < grid_.height; v += stride) {
      for (int u = stride / 2; u < grid_.width; u += stride) {
        const Eigen::Vector3d ray = cam_from_pixel * Eigen::Vector3d(u, v, 1.0);
        const double t =
            scene_->CastRay(world_from_cam.translation(),
                            world_from_cam.linear() * ray.normalized());
        if (std::isfinite(t)) add(u, v, t / ray.norm());
      }
    }
    return points;
  }
  const ImageF depth = TrueDepth(index);
  for (int v = stride / 2; v < grid_.height; v += stride) {
    for (int u = stride / 2; u < grid_.width; u += stride)
      add(u, v, depth(v, u));
  }
  return points;
}

std::vector<uint8_t> SimSequence::GridRgb(size_t index) const {
  if (!has_images_) return {};
  const SimFrame& frame = frames_.at(index);
  const cv::Mat bgr = cv::imread(frame.image_path.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) {
    VGGT_SLAM_THROW_INPUT(frame.image_path.string()
                          << ": cannot be read as an image");
  }
  if (bgr.cols != image_width_ || bgr.rows != image_height_) {
    VGGT_SLAM_THROW_INPUT(frame.image_path.string()
                          << ": " << bgr.cols << "x" << bgr.rows
                          << " differs from the first image's " << image_width_
                          << "x" << image_height_);
  }
  const cv::Mat map(grid_.height,
                    grid_.width,
                    CV_32FC2,
                    const_cast<float*>(image_coordinates_.data()));
  cv::Mat resampled;
  cv::remap(bgr,
            resampled,
            map,
            cv::noArray(),
            cv::INTER_LINEAR,
            cv::BORDER_REPLICATE);
  cv::cvtColor(resampled, resampled, cv::COLOR_BGR2RGB);
  return std::vector<uint8_t>(resampled.datastart, resampled.dataend);
}

}  // namespace vggt_slam
