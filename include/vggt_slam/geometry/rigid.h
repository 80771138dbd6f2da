// Rigid and similarity transforms on Eigen types.
//
// Conventions: rotations are proper (det +1); quaternions are named by their
// component order (`xyzw` scalar last as in TUM files and VGGT's pose
// encoding, `wxyz` scalar first as in COLMAP). Transforms are named by what
// they map, e.g. `world_from_cam` maps camera-frame points into the world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vggt_slam {

using Rigid3d = Eigen::Isometry3d;

// Builds a rotation from a unit quaternion given scalar-last.
Eigen::Matrix3d RotationFromQuaternionXyzw(const Eigen::Vector4d& q_xyzw);
// The unit quaternion of `rotation`, scalar-last, with w >= 0.
Eigen::Vector4d QuaternionXyzwFromRotation(const Eigen::Matrix3d& rotation);

// x -> scale * rotation * x + translation.
struct Sim3d {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return scale * (rotation * point) + translation;
  }
  // Applies the similarity to a rigid pose (world_from_cam): the position is
  // mapped as a point, the orientation is rotated; scale does not enter R.
  Rigid3d TransformPose(const Rigid3d& world_from_cam) const;
  Eigen::Matrix4d ToMatrix() const;
  Sim3d Inverse() const;
};

// Least-squares similarity (or rigid motion when `estimate_scale` is false)
// mapping `source` points onto `target` points (Umeyama 1991, with the
// reflection fix), as evo and TUM's tools compute it.
// Throws InputError with `what` in the message when there are fewer than 3
// points, the counts differ, or the points are degenerate (rank of the
// cross-covariance below 2, e.g. all points on one line).
Sim3d EstimateSimilarity(const Eigen::Matrix3Xd& source,
                         const Eigen::Matrix3Xd& target,
                         bool estimate_scale,
                         const char* what = "alignment");

}  // namespace vggt_slam
