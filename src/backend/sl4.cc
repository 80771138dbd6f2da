#include "vggt_slam/backend/sl4.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Row-major index of entry (row, col) of a 4x4 matrix.
constexpr int Index(int row, int col) { return 4 * row + col; }

// Upper-triangle pairs in the order of both bases' off-diagonal generators.
constexpr int kPairs[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};

Eigen::Matrix<double, 16, 15> MakeOrthonormalHat() {
  const double inv_sqrt2 = 1.0 / std::sqrt(2.0);
  const double inv_sqrt6 = 1.0 / std::sqrt(6.0);
  const double inv_sqrt12 = 1.0 / std::sqrt(12.0);
  Eigen::Matrix<double, 16, 15> hat = Eigen::Matrix<double, 16, 15>::Zero();
  for (int k = 0; k < 6; ++k) {
    const int i = kPairs[k][0];
    const int j = kPairs[k][1];
    hat(Index(i, j), k) = inv_sqrt2;
    hat(Index(j, i), k) = -inv_sqrt2;
    hat(Index(i, j), 6 + k) = inv_sqrt2;
    hat(Index(j, i), 6 + k) = inv_sqrt2;
  }
  hat(Index(0, 0), 12) = inv_sqrt2;
  hat(Index(1, 1), 12) = -inv_sqrt2;
  hat(Index(0, 0), 13) = inv_sqrt6;
  hat(Index(1, 1), 13) = inv_sqrt6;
  hat(Index(2, 2), 13) = -2.0 * inv_sqrt6;
  for (int d = 0; d < 3; ++d) hat(Index(d, d), 14) = inv_sqrt12;
  hat(Index(3, 3), 14) = -3.0 * inv_sqrt12;
  return hat;
}

Eigen::Matrix<double, 16, 15> MakeLegacyHat() {
  Eigen::Matrix<double, 16, 15> hat = Eigen::Matrix<double, 16, 15>::Zero();
  int k = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      if (i != j) hat(Index(i, j), k++) = 1.0;
    }
  }
  for (int d = 0; d < 3; ++d) {
    hat(Index(d, d), 12 + d) = 1.0;
    hat(Index(d + 1, d + 1), 12 + d) = -1.0;
  }
  return hat;
}

Eigen::Matrix<double, 15, 16> MakeLegacyVee() {
  Eigen::Matrix<double, 15, 16> vee = Eigen::Matrix<double, 15, 16>::Zero();
  int k = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      if (i != j) vee(k++, Index(i, j)) = 1.0;
    }
  }
  // The pre-2026 reading of the diagonal (a = A00, b = A00 + A11, c = -A33):
  // exact on traceless matrices, and what the authors' residuals saw on the
  // (not traceless) first-order chart.
  vee(12, Index(0, 0)) = 1.0;
  vee(13, Index(0, 0)) = 1.0;
  vee(13, Index(1, 1)) = 1.0;
  vee(14, Index(3, 3)) = -1.0;
  return vee;
}

bool IsFinite(double value) { return std::isfinite(value); }

}  // namespace

const char* Sl4BasisName(Sl4Basis basis) {
  switch (basis) {
    case Sl4Basis::kOrthonormal:
      return "orthonormal";
    case Sl4Basis::kLegacy:
      return "legacy";
  }
  return "unknown";
}

Sl4Basis ParseSl4Basis(const std::string& name, const std::string& option) {
  for (Sl4Basis basis : {Sl4Basis::kOrthonormal, Sl4Basis::kLegacy}) {
    if (name == Sl4BasisName(basis)) return basis;
  }
  VGGT_SLAM_THROW_INPUT(option << ": unknown SL(4) basis '" << name
                               << "'; expected orthonormal or legacy");
}

const Eigen::Matrix<double, 16, 15>& Sl4HatMatrix(Sl4Basis basis) {
  static const Eigen::Matrix<double, 16, 15> kOrthonormal =
      MakeOrthonormalHat();
  static const Eigen::Matrix<double, 16, 15> kLegacy = MakeLegacyHat();
  return basis == Sl4Basis::kOrthonormal ? kOrthonormal : kLegacy;
}

const Eigen::Matrix<double, 15, 16>& Sl4VeeMatrix(Sl4Basis basis) {
  // The orthonormal basis' Vee is the transpose of its Hat (Frobenius
  // projection onto the generators).
  static const Eigen::Matrix<double, 15, 16> kOrthonormal =
      MakeOrthonormalHat().transpose();
  static const Eigen::Matrix<double, 15, 16> kLegacy = MakeLegacyVee();
  return basis == Sl4Basis::kOrthonormal ? kOrthonormal : kLegacy;
}

Eigen::Matrix4d Sl4Hat(const Vector15d& xi, Sl4Basis basis) {
  const Eigen::Matrix<double, 16, 1> flat = Sl4HatMatrix(basis) * xi;
  return Eigen::Map<const Matrix4dRowMajor>(flat.data());
}

Vector15d Sl4Vee(const Eigen::Matrix4d& matrix, Sl4Basis basis) {
  const Matrix4dRowMajor row_major = matrix;
  return Sl4VeeMatrix(basis) *
         Eigen::Map<const Eigen::Matrix<double, 16, 1>>(row_major.data());
}

bool TryNormalizeSl4(const Eigen::Matrix4d& matrix, Eigen::Matrix4d* result) {
  if (!matrix.allFinite()) return false;
  const double det = matrix.determinant();
  if (!(det > 0.0) || !IsFinite(det)) return false;
  const Eigen::Matrix4d normalized = matrix / std::pow(det, 0.25);
  if (!normalized.allFinite()) return false;
  *result = normalized;
  return true;
}

Eigen::Matrix4d NormalizeSl4(const Eigen::Matrix4d& matrix,
                             const std::string& context) {
  Eigen::Matrix4d result;
  if (TryNormalizeSl4(matrix, &result)) return result;
  if (!matrix.allFinite()) {
    VGGT_SLAM_THROW_INPUT(context << ": 4x4 homography has non-finite entries; "
                                     "expected a finite matrix with positive "
                                     "determinant");
  }
  VGGT_SLAM_THROW_INPUT(
      context << ": 4x4 homography has determinant " << matrix.determinant()
              << "; SL(4) needs a positive determinant (a non-positive one "
                 "means a singular or orientation-reversing transform)");
}

Eigen::Matrix4d Sl4Exp(const Vector15d& xi, Sl4Basis basis) {
  const Eigen::Matrix4d exponential = Sl4Hat(xi, basis).exp();
  // det(exp(A)) = exp(tr A) = 1 in exact arithmetic; renormalise round-off.
  return NormalizeSl4(exponential, "SL(4) exponential");
}

Vector15d Sl4Log(const Eigen::Matrix4d& world_from_node,
                 Sl4Basis basis,
                 const std::string& context) {
  // Eigen computes a real matrix's logarithm through complex arithmetic and
  // keeps the real part, which is silently wrong when the principal
  // logarithm does not exist: refuse eigenvalues on the negative real axis.
  const Eigen::Vector4cd eigenvalues =
      Eigen::EigenSolver<Eigen::Matrix4d>(world_from_node, false).eigenvalues();
  for (int i = 0; i < 4; ++i) {
    const std::complex<double> lambda = eigenvalues[i];
    if (lambda.real() <= 0.0 &&
        std::abs(lambda.imag()) <= 1e-12 * std::abs(lambda)) {
      VGGT_SLAM_THROW_INPUT(context << ": matrix has the eigenvalue "
                                    << lambda.real()
                                    << " on the negative real axis; its "
                                       "principal logarithm does not exist");
    }
  }
  const Eigen::Matrix4d logarithm = world_from_node.log();
  if (!logarithm.allFinite()) {
    VGGT_SLAM_THROW_INPUT(context << ": matrix logarithm is not finite");
  }
  return Sl4Vee(logarithm, basis);
}

Eigen::Matrix4d Sl4Retract(const Eigen::Matrix4d& world_from_node,
                           const Vector15d& xi,
                           Sl4Basis basis) {
  if (!xi.allFinite()) return world_from_node;
  const Eigen::Matrix4d step = Eigen::Matrix4d::Identity() + Sl4Hat(xi, basis);
  Eigen::Matrix4d normalized_step;
  if (!TryNormalizeSl4(step, &normalized_step)) {
    // Large steps leave the region where I + xi^ has a positive
    // determinant; the exponential is defined everywhere (GTSAM does the
    // same). Steps longer than kMaxExpNorm are shortened first so that it
    // cannot overflow: Plus must still move (Ceres' gradient test measures
    // x - Plus(x, -g), and a Plus that stays put reads as convergence).
    constexpr double kMaxExpNorm = 10.0;
    const double norm = xi.norm();
    const Vector15d bounded =
        norm > kMaxExpNorm ? Vector15d(xi * (kMaxExpNorm / norm)) : xi;
    normalized_step = Sl4Hat(bounded, basis).exp();
    if (!TryNormalizeSl4(normalized_step, &normalized_step)) {
      return world_from_node;
    }
  }
  Eigen::Matrix4d result;
  if (!TryNormalizeSl4(world_from_node * normalized_step, &result)) {
    return world_from_node;
  }
  return result;
}

Vector15d Sl4LocalCoordinates(const Eigen::Matrix4d& world_from_a,
                              const Eigen::Matrix4d& world_from_b,
                              Sl4Basis basis) {
  const Eigen::Matrix4d a_from_b = world_from_a.inverse() * world_from_b;
  const double trace = a_from_b.trace();
  if (trace > 0.0 && IsFinite(trace)) {
    return Sl4Vee(4.0 / trace * a_from_b - Eigen::Matrix4d::Identity(), basis);
  }
  Eigen::Matrix4d normalized;
  if (!TryNormalizeSl4(a_from_b, &normalized)) {
    VGGT_SLAM_THROW_INPUT("SL(4) local coordinates: H_a^-1 H_b has determinant "
                          << a_from_b.determinant()
                          << "; both points must lie in SL(4)");
  }
  return Sl4Log(normalized, basis, "SL(4) local coordinates");
}

Eigen::Matrix4d Sl4FromRigid(const Rigid3d& transform) {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = transform.linear();
  matrix.topRightCorner<3, 1>() = transform.translation();
  return matrix;
}

Eigen::Matrix4d Sl4FromSim3(const Sim3d& transform,
                            const std::string& context) {
  if (!(transform.scale > 0.0) || !IsFinite(transform.scale)) {
    VGGT_SLAM_THROW_INPUT(context << ": similarity scale " << transform.scale
                                  << " must be a positive finite number");
  }
  return NormalizeSl4(transform.ToMatrix(), context);
}

Sim3d Sim3FromSl4(const Eigen::Matrix4d& matrix, const std::string& context) {
  if (!matrix.allFinite() || matrix(3, 3) == 0.0) {
    VGGT_SLAM_THROW_INPUT(context << ": homography with H33 = " << matrix(3, 3)
                                  << " is not a finite similarity");
  }
  const Eigen::Matrix4d affine = matrix / matrix(3, 3);
  const Eigen::Matrix3d linear = affine.topLeftCorner<3, 3>();
  const double det = linear.determinant();
  if (!(det > 0.0)) {
    VGGT_SLAM_THROW_INPUT(context << ": the 3x3 block has determinant " << det
                                  << "; a similarity needs a positive one");
  }
  Sim3d result;
  result.scale = std::cbrt(det);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      linear, Eigen::ComputeFullU | Eigen::ComputeFullV);
  result.rotation = svd.matrixU() * svd.matrixV().transpose();
  result.translation = affine.topRightCorner<3, 1>();
  return result;
}

}  // namespace vggt_slam
