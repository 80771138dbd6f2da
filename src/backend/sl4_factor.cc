#include "sl4_factor.h"

#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

using Matrix16d = Eigen::Matrix<double, 16, 16, Eigen::RowMajor>;
using Vector16d = Eigen::Matrix<double, 16, 1>;

// The 16x16 matrix of X -> left X right on row-major vectors:
// rowmajor_vec(L X R) = kron(L, R^T) rowmajor_vec(X).
Matrix16d SandwichMatrix(const Eigen::Matrix4d& left,
                         const Eigen::Matrix4d& right) {
  Matrix16d result;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      result.block<4, 4>(4 * i, 4 * j) = left(i, j) * right.transpose();
    }
  }
  return result;
}

// Frechet derivative of the principal matrix logarithm at `matrix`, as the
// 16x16 map of row-major directions: log([[M, E], [0, M]]) has
// L_log(M, E) in its upper-right block (Higham, Functions of Matrices,
// Thm. 3.6), exact up to round-off.
Matrix16d LogDerivative(const Eigen::Matrix4d& matrix) {
  Matrix16d derivative;
  Eigen::Matrix<double, 8, 8> block = Eigen::Matrix<double, 8, 8>::Zero();
  block.topLeftCorner<4, 4>() = matrix;
  block.bottomRightCorner<4, 4>() = matrix;
  for (int j = 0; j < 16; ++j) {
    block.topRightCorner<4, 4>().setZero();
    block(j / 4, 4 + j % 4) = 1.0;
    const Eigen::Matrix<double, 8, 8> logarithm = block.log();
    const Matrix4dRowMajor upper_right = logarithm.topRightCorner<4, 4>();
    derivative.col(j) = Eigen::Map<const Vector16d>(upper_right.data());
  }
  return derivative;
}

}  // namespace

Sl4Manifold::Sl4Manifold(Sl4Basis basis) : basis_(basis) {
  const Eigen::Matrix<double, 16, 15>& hat = Sl4HatMatrix(basis_);
  for (int column = 0; column < 15; ++column) {
    for (int row = 0; row < 16; ++row) {
      if (hat(row, column) != 0.0) {
        hat_entries_.push_back({row, column, hat(row, column)});
      }
    }
  }
}

bool Sl4Manifold::Plus(const double* x,
                       const double* delta,
                       double* x_plus_delta) const {
  const Eigen::Matrix4d h = Eigen::Map<const Matrix4dRowMajor>(x);
  Eigen::Map<Matrix4dRowMajor> result(x_plus_delta);
  result = Sl4Retract(h, Eigen::Map<const Vector15d>(delta), basis_);
  return true;
}

bool Sl4Manifold::PlusJacobian(const double* x, double* jacobian) const {
  // d/d xi [x (I + xi^) / det(I + xi^)^(1/4)] at 0 = x G_k (G_k traceless),
  // so column k is kron(x, I) rowmajor_vec(G_k).
  const Eigen::Map<const Matrix4dRowMajor> h(x);
  const Eigen::Matrix<double, 16, 15>& hat = Sl4HatMatrix(basis_);
  Eigen::Map<Eigen::Matrix<double, 16, 15, Eigen::RowMajor>> result(jacobian);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      result.row(4 * r + c) = h(r, 0) * hat.row(c) + h(r, 1) * hat.row(4 + c) +
                              h(r, 2) * hat.row(8 + c) +
                              h(r, 3) * hat.row(12 + c);
    }
  }
  return true;
}

bool Sl4Manifold::RightMultiplyByPlusJacobian(const double* x,
                                              int num_rows,
                                              const double* ambient_matrix,
                                              double* tangent_matrix) const {
  // PlusJacobian = kron(x, I) hat on row-major vectors, so column 4s + d of
  // ambient kron(x, I) is sum_r ambient(:, 4r + d) x(r, s).
  using RowMajorX16 =
      Eigen::Matrix<double, Eigen::Dynamic, 16, Eigen::RowMajor>;
  using RowMajorX15 =
      Eigen::Matrix<double, Eigen::Dynamic, 15, Eigen::RowMajor>;
  const Eigen::Map<const Matrix4dRowMajor> h(x);
  const Eigen::Map<const RowMajorX16> ambient(ambient_matrix, num_rows, 16);
  Eigen::Matrix<double, Eigen::Dynamic, 16> mixed(num_rows, 16);
  for (int s = 0; s < 4; ++s) {
    for (int d = 0; d < 4; ++d) {
      mixed.col(4 * s + d) =
          h(0, s) * ambient.col(d) + h(1, s) * ambient.col(4 + d) +
          h(2, s) * ambient.col(8 + d) + h(3, s) * ambient.col(12 + d);
    }
  }
  Eigen::Map<RowMajorX15> tangent(tangent_matrix, num_rows, 15);
  tangent.setZero();
  for (const HatEntry& entry : hat_entries_) {
    tangent.col(entry.column) += entry.value * mixed.col(entry.row);
  }
  return true;
}

bool Sl4Manifold::Minus(const double* y,
                        const double* x,
                        double* y_minus_x) const {
  try {
    Eigen::Map<Vector15d> result(y_minus_x);
    result = Sl4LocalCoordinates(Eigen::Map<const Matrix4dRowMajor>(x),
                                 Eigen::Map<const Matrix4dRowMajor>(y),
                                 basis_);
  } catch (const InputError&) {
    return false;
  }
  return true;
}

bool Sl4Manifold::MinusJacobian(const double* x, double* jacobian) const {
  // Minus(y, x) = Vee(4 M / tr M - I), M = x^-1 y. At y = x, M = I and
  // dM = x^-1 dy, so d(4 M / tr M) = dM - tr(dM) I / 4.
  const Eigen::Matrix4d h_inverse =
      Eigen::Map<const Matrix4dRowMajor>(x).inverse();
  Matrix16d d_m = SandwichMatrix(h_inverse, Eigen::Matrix4d::Identity());
  const Eigen::Matrix<double, 1, 16> trace_row =
      d_m.row(0) + d_m.row(5) + d_m.row(10) + d_m.row(15);
  for (int d = 0; d < 4; ++d) d_m.row(5 * d) -= 0.25 * trace_row;
  Eigen::Map<Eigen::Matrix<double, 15, 16, Eigen::RowMajor>> result(jacobian);
  result = Sl4VeeMatrix(basis_) * d_m;
  return true;
}

Sl4BetweenCost::Sl4BetweenCost(const Eigen::Matrix4d& a_from_b_measured,
                               double sigma,
                               Sl4Basis basis,
                               BetweenChart chart)
    : measured_inverse_(a_from_b_measured.inverse()),
      inverse_sigma_(1.0 / sigma),
      basis_(basis),
      chart_(chart) {}

bool Sl4BetweenCost::Evaluate(double const* const* parameters,
                              double* residuals,
                              double** jacobians) const {
  const Eigen::Matrix4d h_a = Eigen::Map<const Matrix4dRowMajor>(parameters[0]);
  const Eigen::Matrix4d h_b = Eigen::Map<const Matrix4dRowMajor>(parameters[1]);
  const Eigen::Matrix4d h_a_inverse = h_a.inverse();
  const Eigen::Matrix4d left = measured_inverse_ * h_a_inverse;  // Z^-1 H_a^-1
  const Eigen::Matrix4d relative = left * h_b;  // Z^-1 H_a^-1 H_b
  const Eigen::Matrix<double, 15, 16>& vee = Sl4VeeMatrix(basis_);
  Eigen::Map<Vector15d> residual(residuals);

  // de = vee_chart * rowmajor_vec(d relative).
  Eigen::Matrix<double, 15, 16> vee_chart;
  if (chart_ == BetweenChart::kFirstOrder) {
    residual = Sl4Vee(relative - Eigen::Matrix4d::Identity(), basis_);
    vee_chart = vee;
  } else {
    try {
      residual = Sl4Log(relative, basis_, "between factor");
    } catch (const InputError&) {
      return false;  // no principal logarithm: Ceres rejects the step
    }
    if (jacobians != nullptr) vee_chart = vee * LogDerivative(relative);
  }
  residual *= inverse_sigma_;
  if (jacobians == nullptr) return true;

  // d relative = left dH_b and d relative = -left dH_a W, W = H_a^-1 H_b
  // (from d(H^-1) = -H^-1 dH H^-1). With V = vee_chart and column 4i + j of
  // V acting on entry (i, j), the Kronecker structure gives
  //   dH_b:  column 4k + l = sum_i left(i, k) V(:, 4i + l)  =: T(:, 4k + l),
  //   dH_a:  column 4k + l = -sum_j T(:, 4k + j) W(l, j),
  // a quarter of the work of multiplying V by the 16x16 sandwich matrices.
  Eigen::Matrix<double, 15, 16> t;
  for (int k = 0; k < 4; ++k) {
    t.middleCols<4>(4 * k) = left(0, k) * vee_chart.middleCols<4>(0) +
                             left(1, k) * vee_chart.middleCols<4>(4) +
                             left(2, k) * vee_chart.middleCols<4>(8) +
                             left(3, k) * vee_chart.middleCols<4>(12);
  }
  t *= inverse_sigma_;
  using JacobianMap =
      Eigen::Map<Eigen::Matrix<double, 15, 16, Eigen::RowMajor>>;
  if (jacobians[0] != nullptr) {
    const Eigen::Matrix4d w_transpose = (h_a_inverse * h_b).transpose();
    JacobianMap jacobian_a(jacobians[0]);
    for (int k = 0; k < 4; ++k) {
      jacobian_a.middleCols<4>(4 * k).noalias() =
          -t.middleCols<4>(4 * k) * w_transpose;
    }
  }
  if (jacobians[1] != nullptr) {
    JacobianMap jacobian_b(jacobians[1]);
    jacobian_b = t;
  }
  return true;
}

}  // namespace vggt_slam
