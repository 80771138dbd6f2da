#include "vggt_slam/geometry/rigid.h"

#include <Eigen/SVD>
#include <limits>

#include "vggt_slam/util/error.h"

namespace vggt_slam {

Eigen::Matrix3d RotationFromQuaternionXyzw(const Eigen::Vector4d& q_xyzw) {
  const Eigen::Quaterniond q(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
  return q.normalized().toRotationMatrix();
}

Eigen::Vector4d QuaternionXyzwFromRotation(const Eigen::Matrix3d& rotation) {
  Eigen::Quaterniond q(rotation);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

Rigid3d Sim3d::TransformPose(const Rigid3d& world_from_cam) const {
  Rigid3d result = Rigid3d::Identity();
  result.linear() = rotation * world_from_cam.linear();
  result.translation() = (*this) * world_from_cam.translation();
  return result;
}

Eigen::Matrix4d Sim3d::ToMatrix() const {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = scale * rotation;
  matrix.topRightCorner<3, 1>() = translation;
  return matrix;
}

Sim3d Sim3d::Inverse() const {
  Sim3d inverse;
  inverse.scale = 1.0 / scale;
  inverse.rotation = rotation.transpose();
  inverse.translation = -inverse.scale * (inverse.rotation * translation);
  return inverse;
}

Sim3d EstimateSimilarity(const Eigen::Matrix3Xd& source,
                         const Eigen::Matrix3Xd& target,
                         bool estimate_scale,
                         const char* what) {
  if (source.cols() != target.cols()) {
    VGGT_SLAM_THROW_INPUT(what << ": " << source.cols() << " source and "
                               << target.cols()
                               << " target points; they must pair up");
  }
  if (source.cols() < 3) {
    VGGT_SLAM_THROW_INPUT(what << ": needs at least 3 point pairs, got "
                               << source.cols());
  }
  // Same rank test as evo (numpy's matrix_rank tolerance) so that degenerate
  // input is refused exactly where evo refuses it.
  const double inv_n = 1.0 / static_cast<double>(source.cols());
  const Eigen::Vector3d source_mean = source.rowwise().mean();
  const Eigen::Vector3d target_mean = target.rowwise().mean();
  const Eigen::Matrix3d covariance =
      (target.colwise() - target_mean) *
      (source.colwise() - source_mean).transpose() * inv_n;
  const Eigen::Vector3d singular_values =
      Eigen::JacobiSVD<Eigen::Matrix3d>(covariance).singularValues();
  const double tolerance =
      singular_values[0] * 3.0 * std::numeric_limits<double>::epsilon();
  const int rank = (singular_values.array() > tolerance).count();
  if (rank < 2) {
    VGGT_SLAM_THROW_INPUT(
        what << ": the " << source.cols()
             << " positions are degenerate (all on one line or one point); a "
                "rotation cannot be determined. Use --alignment none or a "
                "trajectory that moves in two directions");
  }
  const Eigen::Matrix4d transform =
      Eigen::umeyama(source, target, estimate_scale);
  Sim3d result;
  const Eigen::Matrix3d scaled_rotation = transform.topLeftCorner<3, 3>();
  result.scale = estimate_scale ? std::cbrt(scaled_rotation.determinant()) : 1.0;
  result.rotation = scaled_rotation / result.scale;
  result.translation = transform.topRightCorner<3, 1>();
  return result;
}

}  // namespace vggt_slam
