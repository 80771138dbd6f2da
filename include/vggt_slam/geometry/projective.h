// Projective cameras: the RQ decomposition and the recovery of a pinhole
// camera from a 3x4 projection matrix (Hartley & Zisserman, ch. 6). The one
// home of both: the global reconstruction (backend/reconstruction.h) and the
// simulator's distorted submap cameras (sim/simulator.cc) use them.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

// M = upper * rotation with `upper` upper-triangular with a positive diagonal
// and `rotation` orthogonal (det = sign of det M). Throws InputError naming
// `context` when M is singular or not finite.
void RqDecomposition(const Eigen::Matrix3d& matrix,
                     Eigen::Matrix3d* upper,
                     Eigen::Matrix3d* rotation,
                     const std::string& context);

// A pinhole camera recovered from a projection matrix.
struct ProjectiveCamera {
  Eigen::Matrix3d intrinsics = Eigen::Matrix3d::Identity();  // K', K'33 = 1
  Rigid3d cam_from_world = Rigid3d::Identity();              // det R = +1
};
// P ~ K' [R | t] with K' upper-triangular, positive diagonal, K'33 = 1 and
// det R = +1 (P's sign is chosen accordingly). Throws InputError naming
// `context` when the left 3x3 block is singular or P is not finite.
ProjectiveCamera DecomposeProjection(const Matrix34d& projection,
                                     const std::string& context);

}  // namespace vggt_slam
