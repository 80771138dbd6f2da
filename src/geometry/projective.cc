#include "vggt_slam/geometry/projective.h"

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

void RqDecomposition(const Eigen::Matrix3d& matrix,
                     Eigen::Matrix3d* upper,
                     Eigen::Matrix3d* rotation,
                     const std::string& context) {
  if (!matrix.allFinite()) {
    VGGT_SLAM_THROW_INPUT(context << ": matrix to decompose is not finite");
  }
  const Eigen::Vector3d singular_values =
      Eigen::JacobiSVD<Eigen::Matrix3d>(matrix).singularValues();
  if (!(singular_values[2] > 1e-12 * singular_values[0])) {
    VGGT_SLAM_THROW_INPUT(context << ": 3x3 block of the projection is "
                                     "singular (singular values "
                                  << singular_values.transpose()
                                  << "); no camera can be recovered");
  }
  // With J the exchange matrix, QR of (J M)^T = Q~ R~ gives
  // M = (J R~^T J)(J Q~^T): upper-triangular times orthogonal.
  Eigen::Matrix3d exchange = Eigen::Matrix3d::Zero();
  exchange(0, 2) = exchange(1, 1) = exchange(2, 0) = 1.0;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr(
      (exchange * matrix).transpose());
  const Eigen::Matrix3d r_tilde = qr.matrixQR().triangularView<Eigen::Upper>();
  const Eigen::Matrix3d q_tilde = qr.householderQ();
  Eigen::Matrix3d u = exchange * r_tilde.transpose() * exchange;
  Eigen::Matrix3d q = exchange * q_tilde.transpose();
  // Move signs so the diagonal is positive: U D and D Q with D = D^-1.
  for (int i = 0; i < 3; ++i) {
    if (u(i, i) < 0.0) {
      u.col(i) *= -1.0;
      q.row(i) *= -1.0;
    }
  }
  *upper = u.triangularView<Eigen::Upper>();
  *rotation = q;
}

ProjectiveCamera DecomposeProjection(const Matrix34d& projection,
                                     const std::string& context) {
  if (!projection.allFinite()) {
    VGGT_SLAM_THROW_INPUT(context << ": projection matrix is not finite");
  }
  // P is defined up to scale: pick the sign that makes det R = +1 possible
  // with a positive-diagonal K'.
  const Matrix34d p = projection.leftCols<3>().determinant() < 0.0
                          ? Matrix34d(-projection)
                          : projection;
  Eigen::Matrix3d upper;
  Eigen::Matrix3d rotation;
  RqDecomposition(p.leftCols<3>(), &upper, &rotation, context);
  ProjectiveCamera camera;
  camera.intrinsics = upper / upper(2, 2);
  camera.cam_from_world.linear() = rotation;
  camera.cam_from_world.translation() =
      upper.triangularView<Eigen::Upper>().solve(Eigen::Vector3d(p.col(3)));
  return camera;
}

}  // namespace vggt_slam
