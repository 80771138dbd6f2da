#include "vggt_slam/io/trajectory.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <ostream>
#include <sstream>
#include <system_error>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTumLayout = "t tx ty tz qx qy qz qw";
constexpr const char* kKittiLayout =
    "r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz";

bool IsCommentOrBlank(std::string_view line) {
  const std::string_view trimmed = Trim(line);
  return trimmed.empty() || trimmed.front() == '#';
}

// Parses exactly `count` numbers from one line, naming file, line and the
// expected layout in every error.
template <size_t kCount>
std::array<double, kCount> ParseNumbers(const fs::path& path,
                                        size_t line_number,
                                        std::string_view line,
                                        const char* layout) {
  const std::vector<std::string_view> fields = SplitFields(line);
  if (fields.size() != kCount) {
    VGGT_SLAM_THROW_INPUT(path.string() << ":" << line_number << ": expected "
                                        << kCount << " columns (" << layout
                                        << "), found " << fields.size());
  }
  std::array<double, kCount> values{};
  for (size_t i = 0; i < kCount; ++i) {
    const std::optional<double> value = ParseDouble(fields[i]);
    if (!value || !std::isfinite(*value)) {
      VGGT_SLAM_THROW_INPUT(
          path.string() << ":" << line_number << ": column " << i + 1 << " ('"
                        << fields[i] << "') is not a finite number; expected "
                        << kCount << " numbers (" << layout << ")");
    }
    values[i] = *value;
  }
  return values;
}

// Throws unless `rotation` is a proper rotation within kUnitTolerance.
void CheckRotation(const fs::path& path,
                   size_t line_number,
                   const Eigen::Matrix3d& rotation) {
  const double deviation =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity())
          .cwiseAbs()
          .maxCoeff();
  if (deviation > kUnitTolerance || rotation.determinant() <= 0.0) {
    VGGT_SLAM_THROW_INPUT(
        path.string() << ":" << line_number
                      << ": the 3x3 block is not a rotation (max |R^T R - I| = "
                      << deviation << ", det = " << rotation.determinant()
                      << "; need orthonormal within " << kUnitTolerance
                      << " and det > 0)");
  }
}

struct TimedPose {
  double timestamp_s;
  Rigid3d world_from_cam;
  size_t line_number;
};

// Sorts by time (stable, so the file order decides among equal stamps) and
// keeps the first pose of each stamp, warning about both.
Trajectory SortAndDeduplicate(const fs::path& path,
                              std::vector<TimedPose> poses,
                              ReadWarnings* warnings) {
  const auto earlier = [](const TimedPose& a, const TimedPose& b) {
    return a.timestamp_s < b.timestamp_s;
  };
  const auto unsorted =
      std::is_sorted_until(poses.begin(), poses.end(), earlier);
  if (unsorted != poses.end()) {
    if (warnings) {
      std::ostringstream message;
      message << path.string() << ":" << unsorted->line_number << ": timestamp "
              << std::to_string(unsorted->timestamp_s)
              << " goes back in time; sorted all poses by timestamp";
      warnings->push_back(message.str());
    }
    std::stable_sort(poses.begin(), poses.end(), earlier);
  }
  Trajectory trajectory;
  trajectory.timestamps_s.reserve(poses.size());
  trajectory.world_from_cam.reserve(poses.size());
  size_t duplicates = 0;
  std::string first_duplicate;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (i > 0 && poses[i].timestamp_s == trajectory.timestamps_s.back()) {
      if (duplicates++ == 0) {
        first_duplicate = std::to_string(poses[i].line_number) +
                          " repeats timestamp " +
                          std::to_string(poses[i].timestamp_s);
      }
      continue;
    }
    trajectory.timestamps_s.push_back(poses[i].timestamp_s);
    trajectory.world_from_cam.push_back(poses[i].world_from_cam);
  }
  if (duplicates > 0 && warnings) {
    warnings->push_back(path.string() + ":" + first_duplicate + "; dropped " +
                        std::to_string(duplicates) +
                        " pose(s) with duplicate timestamps, keeping the "
                        "first of each");
  }
  return trajectory;
}

void ThrowIfEmpty(const fs::path& path, const Trajectory& trajectory) {
  if (trajectory.size() == 0) {
    VGGT_SLAM_THROW_INPUT(path.string() << ": no poses found");
  }
}

// The frame number of "frame-NNNNNN.pose.txt", or nullopt for other names.
std::optional<long long> SevenScenesFrameNumber(const std::string& name) {
  constexpr std::string_view kPrefix = "frame-";
  constexpr std::string_view kSuffix = ".pose.txt";
  if (!StartsWith(name, kPrefix) || !EndsWith(name, kSuffix) ||
      name.size() <= kPrefix.size() + kSuffix.size()) {
    return std::nullopt;
  }
  const std::string_view digits = std::string_view(name).substr(
      kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
  if (!std::all_of(digits.begin(), digits.end(), [](char c) {
        return c >= '0' && c <= '9';
      })) {
    return std::nullopt;
  }
  return ParseInt(digits);
}

Rigid3d ReadSevenScenesPoseFile(const fs::path& path) {
  Eigen::Matrix4d matrix;
  int row = 0;
  const std::vector<std::string> lines = ReadLines(path);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsCommentOrBlank(lines[i])) continue;
    if (row == 4) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ":" << i + 1
                            << ": more than 4 rows; a 7-Scenes pose file holds "
                               "one 4x4 matrix");
    }
    const auto values =
        ParseNumbers<4>(path, i + 1, lines[i], "one row of the 4x4 pose");
    matrix.row(row++) = Eigen::Map<const Eigen::RowVector4d>(values.data());
    if (row == 4) {
      const Eigen::RowVector4d expected(0, 0, 0, 1);
      if ((matrix.row(3) - expected).cwiseAbs().maxCoeff() > kUnitTolerance) {
        VGGT_SLAM_THROW_INPUT(path.string() << ":" << i + 1
                                            << ": the last row must be "
                                               "'0 0 0 1'");
      }
      CheckRotation(path, i + 1, matrix.topLeftCorner<3, 3>());
    }
  }
  if (row != 4) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": expected 4 rows of 4 numbers, found " << row
                          << " row(s)");
  }
  Rigid3d world_from_cam = Rigid3d::Identity();
  world_from_cam.linear() = matrix.topLeftCorner<3, 3>();
  world_from_cam.translation() = matrix.topRightCorner<3, 1>();
  return world_from_cam;
}

// Shortest text that parses back to exactly `value`.
void AppendNumber(double value, std::string* line) {
  std::array<char, 32> buffer{};
  const auto [end, error] =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  VGGT_SLAM_CHECK(error == std::errc(), "to_chars failed for " << value);
  if (!line->empty()) line->push_back(' ');
  line->append(buffer.data(), end);
}

}  // namespace

TrajectoryFormat ParseTrajectoryFormat(const std::string& name) {
  const std::string lower = ToLower(name);
  if (lower == "tum") return TrajectoryFormat::kTum;
  if (lower == "kitti") return TrajectoryFormat::kKitti;
  if (lower == "7scenes") return TrajectoryFormat::kSevenScenes;
  VGGT_SLAM_THROW_INPUT("unknown trajectory format '"
                        << name << "'; valid: tum, kitti, 7scenes");
}

std::string TrajectoryFormatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kKitti:
      return "kitti";
    case TrajectoryFormat::kSevenScenes:
      return "7scenes";
  }
  VGGT_SLAM_CHECK(false, "unhandled trajectory format");
}

Trajectory ReadTumTrajectory(const fs::path& path, ReadWarnings* warnings) {
  const std::vector<std::string> lines = ReadLines(path);
  std::vector<TimedPose> poses;
  poses.reserve(lines.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsCommentOrBlank(lines[i])) continue;
    const size_t line_number = i + 1;
    const auto values =
        ParseNumbers<8>(path, line_number, lines[i], kTumLayout);
    const Eigen::Vector4d q_xyzw(values[4], values[5], values[6], values[7]);
    const double norm = q_xyzw.norm();
    if (norm == 0.0) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ":" << line_number
                            << ": zero quaternion (qx qy qz qw = 0 0 0 0); "
                               "need a unit quaternion");
    }
    if (std::abs(norm - 1.0) > kUnitTolerance) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ":" << line_number << ": quaternion norm "
                            << norm << " is not 1 (accepted: within "
                            << kUnitTolerance << " of 1)");
    }
    Rigid3d world_from_cam = Rigid3d::Identity();
    world_from_cam.linear() = RotationFromQuaternionXyzw(q_xyzw / norm);
    world_from_cam.translation() << values[1], values[2], values[3];
    poses.push_back({values[0], world_from_cam, line_number});
  }
  Trajectory trajectory = SortAndDeduplicate(path, std::move(poses), warnings);
  ThrowIfEmpty(path, trajectory);
  return trajectory;
}

Trajectory ReadKittiTrajectory(const fs::path& path, ReadWarnings*) {
  const std::vector<std::string> lines = ReadLines(path);
  Trajectory trajectory;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsCommentOrBlank(lines[i])) continue;
    const auto values = ParseNumbers<12>(path, i + 1, lines[i], kKittiLayout);
    const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> matrix(
        values.data());
    CheckRotation(path, i + 1, matrix.leftCols<3>());
    Rigid3d world_from_cam = Rigid3d::Identity();
    world_from_cam.linear() = matrix.leftCols<3>();
    world_from_cam.translation() = matrix.col(3);
    trajectory.timestamps_s.push_back(static_cast<double>(trajectory.size()));
    trajectory.world_from_cam.push_back(world_from_cam);
  }
  ThrowIfEmpty(path, trajectory);
  return trajectory;
}

Trajectory ReadSevenScenesPoses(const fs::path& path, ReadWarnings*) {
  std::error_code error;
  if (!fs::is_directory(path, error)) {
    RequireFile(path, "7-Scenes pose file");
    Trajectory trajectory;
    const std::optional<long long> frame =
        SevenScenesFrameNumber(path.filename().string());
    trajectory.timestamps_s.push_back(frame ? static_cast<double>(*frame)
                                            : 0.0);
    trajectory.world_from_cam.push_back(ReadSevenScenesPoseFile(path));
    return trajectory;
  }
  std::vector<std::pair<long long, fs::path>> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(path)) {
    const std::optional<long long> frame =
        SevenScenesFrameNumber(entry.path().filename().string());
    if (frame) files.emplace_back(*frame, entry.path());
  }
  if (files.empty()) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": no frame-NNNNNN.pose.txt files in this folder "
                             "(7-Scenes layout)");
  }
  std::sort(files.begin(), files.end());
  Trajectory trajectory;
  for (size_t i = 0; i < files.size(); ++i) {
    if (i > 0 && files[i].first == files[i - 1].first) {
      VGGT_SLAM_THROW_INPUT(files[i].second.string()
                            << " and " << files[i - 1].second.string()
                            << " have the same frame number");
    }
    trajectory.timestamps_s.push_back(static_cast<double>(files[i].first));
    trajectory.world_from_cam.push_back(
        ReadSevenScenesPoseFile(files[i].second));
  }
  return trajectory;
}

Trajectory ReadTrajectory(const fs::path& path,
                          TrajectoryFormat format,
                          ReadWarnings* warnings) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return ReadTumTrajectory(path, warnings);
    case TrajectoryFormat::kKitti:
      return ReadKittiTrajectory(path, warnings);
    case TrajectoryFormat::kSevenScenes:
      return ReadSevenScenesPoses(path, warnings);
  }
  VGGT_SLAM_CHECK(false, "unhandled trajectory format");
}

void WriteTumTrajectory(const fs::path& path, const Trajectory& trajectory) {
  VGGT_SLAM_CHECK(trajectory.timestamps_s.size() == trajectory.size(),
                  "trajectory has " << trajectory.timestamps_s.size()
                                    << " stamps for " << trajectory.size()
                                    << " poses");
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw (world_from_cam)\n";
    std::string line;
    for (size_t i = 0; i < trajectory.size(); ++i) {
      const Rigid3d& pose = trajectory.world_from_cam[i];
      const Eigen::Vector4d q_xyzw = QuaternionXyzwFromRotation(pose.linear());
      line.clear();
      AppendNumber(trajectory.timestamps_s[i], &line);
      for (int k = 0; k < 3; ++k) AppendNumber(pose.translation()[k], &line);
      for (int k = 0; k < 4; ++k) AppendNumber(q_xyzw[k], &line);
      out << line << '\n';
    }
  });
}

void WriteKittiTrajectory(const fs::path& path, const Trajectory& trajectory) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    std::string line;
    for (const Rigid3d& pose : trajectory.world_from_cam) {
      line.clear();
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 4; ++col) AppendNumber(pose(row, col), &line);
      }
      out << line << '\n';
    }
  });
}

}  // namespace vggt_slam
