// Trajectory files: TUM, KITTI and the 7-Scenes per-frame pose layout.
//
// Poses are camera-to-world (`world_from_cam`) everywhere. Readers throw
// InputError naming the file and the 1-based line for malformed content
// (non-numeric or non-finite fields, wrong column counts, zero or non-unit
// quaternions, rotation blocks that are not rotations).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

struct Trajectory {
  std::vector<double> timestamps_s;  // strictly increasing after reading
  std::vector<Rigid3d> world_from_cam;

  size_t size() const { return world_from_cam.size(); }
};

enum class TrajectoryFormat { kTum, kKitti, kSevenScenes };

// Parses "tum", "kitti" or "7scenes"; throws InputError otherwise.
TrajectoryFormat ParseTrajectoryFormat(const std::string& name);
// The inverse of ParseTrajectoryFormat.
std::string TrajectoryFormatName(TrajectoryFormat format);

// Non-fatal findings while reading (lines re-sorted by time, duplicate stamps
// dropped), one human-readable line each, naming the file.
using ReadWarnings = std::vector<std::string>;

// Largest deviation from unit norm at which a quaternion is still accepted
// (and normalised); also the tolerance on |R^T R - I| for matrix formats.
constexpr double kUnitTolerance = 1e-3;

// TUM: "t tx ty tz qx qy qz qw" per line (fields separated by spaces, tabs
// or commas), '#' comments and blank lines ignored. Quaternions within
// kUnitTolerance of unit norm are normalised, others rejected. Unsorted lines
// are sorted by time (stable) with a warning; of several poses with the same
// stamp the first in the file is kept, with a warning.
Trajectory ReadTumTrajectory(const std::filesystem::path& path,
                             ReadWarnings* warnings = nullptr);

// KITTI: 12 numbers per line (row-major 3x4 world_from_cam), '#' comments and
// blank lines ignored; timestamps are the 0-based pose index so that
// association pairs poses by index. The 3x3 block is kept as stored (evo
// does the same) after checking it is a rotation within kUnitTolerance.
Trajectory ReadKittiTrajectory(const std::filesystem::path& path,
                               ReadWarnings* warnings = nullptr);

// 7-Scenes: a folder of frame-NNNNNN.pose.txt files (4 rows of 4 numbers,
// world_from_cam) or a single such file; timestamps are the frame numbers.
// Throws when the folder holds no pose file.
Trajectory ReadSevenScenesPoses(const std::filesystem::path& path,
                                ReadWarnings* warnings = nullptr);

Trajectory ReadTrajectory(const std::filesystem::path& path,
                          TrajectoryFormat format,
                          ReadWarnings* warnings = nullptr);

// Writers go through WriteFileAtomically and print every number in its
// shortest form that reads back to the same double.
// TUM: "t tx ty tz qx qy qz qw" lines under a '#' header.
void WriteTumTrajectory(const std::filesystem::path& path,
                        const Trajectory& trajectory);
// KITTI: the 12 numbers of the 3x4 world_from_cam per line (no timestamps).
void WriteKittiTrajectory(const std::filesystem::path& path,
                          const Trajectory& trajectory);

}  // namespace vggt_slam
