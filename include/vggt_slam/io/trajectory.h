// Trajectory files: TUM, KITTI and the 7-Scenes per-frame pose layout.
//
// Poses are camera-to-world (`world_from_cam`) everywhere. Readers throw
// InputError naming the file and the 1-based line for malformed content.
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

// Non-fatal findings while reading (duplicate stamps dropped, quaternions
// renormalised, lines re-sorted), one human-readable line each.
using ReadWarnings = std::vector<std::string>;

// TUM: "t tx ty tz qx qy qz qw" per line, '#' comments, blank lines ignored.
// Quaternions within 1e-3 of unit norm are normalised, others rejected.
// Unsorted stamps are sorted; duplicates keep the first and warn.
Trajectory ReadTumTrajectory(const std::filesystem::path& path,
                             ReadWarnings* warnings = nullptr);

// KITTI: 12 numbers per line (row-major 3x4 world_from_cam); timestamps are
// the 0-based line index (pairing is by index).
Trajectory ReadKittiTrajectory(const std::filesystem::path& path,
                               ReadWarnings* warnings = nullptr);

// 7-Scenes: a folder of frame-NNNNNN.pose.txt (4x4 world_from_cam, row-major)
// or a single such file; timestamps are the frame numbers.
Trajectory ReadSevenScenesPoses(const std::filesystem::path& path,
                                ReadWarnings* warnings = nullptr);

Trajectory ReadTrajectory(const std::filesystem::path& path,
                          TrajectoryFormat format,
                          ReadWarnings* warnings = nullptr);

// Writers go through WriteFileAtomically. TUM uses %.6f stamps and %.9g
// values at least; KITTI writes 12 numbers per line.
void WriteTumTrajectory(const std::filesystem::path& path,
                        const Trajectory& trajectory);
void WriteKittiTrajectory(const std::filesystem::path& path,
                          const Trajectory& trajectory);

}  // namespace vggt_slam
