// Ceres pieces of the SL(4) graph (private to the backend module, its tests
// and benchmarks): the manifold of a node and the between factor.
//
// A node's parameter block is its 4x4 H flattened row-major (16 doubles).
#pragma once

#include <ceres/manifold.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "vggt_slam/backend/sl4.h"
#include "vggt_slam/backend/submap_graph.h"

namespace vggt_slam {

// SL(4) with the retraction and exact local coordinates of sl4.h.
class Sl4Manifold final : public ceres::Manifold {
 public:
  explicit Sl4Manifold(Sl4Basis basis);
  int AmbientSize() const override { return 16; }
  int TangentSize() const override { return 15; }
  // Always succeeds with a finite point (Ceres 2.1 aborts on failure).
  bool Plus(const double* x,
            const double* delta,
            double* x_plus_delta) const override;
  // d Plus(x, delta) / d delta at delta = 0: columns rowmajor_vec(x G_k).
  bool PlusJacobian(const double* x, double* jacobian) const override;
  // ambient * PlusJacobian(x) without forming it: (ambient kron(x, I)) hat
  // with hat's few non-zeros, about a third of the dense product's work.
  bool RightMultiplyByPlusJacobian(const double* x,
                                   int num_rows,
                                   const double* ambient_matrix,
                                   double* tangent_matrix) const override;
  bool Minus(const double* y,
             const double* x,
             double* y_minus_x) const override;
  // d Minus(y, x) / d y at y = x.
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  struct HatEntry {
    int row;     // ambient index
    int column;  // tangent index
    double value;
  };

  Sl4Basis basis_;
  std::vector<HatEntry> hat_entries_;  // the non-zeros of Sl4HatMatrix
};

// e = Vee(Z^-1 H_a^-1 H_b - I) / sigma, or Vee(Log(.)) / sigma, with
// analytic Jacobians with respect to both 16-element parameter blocks.
class Sl4BetweenCost final : public ceres::SizedCostFunction<15, 16, 16> {
 public:
  Sl4BetweenCost(const Eigen::Matrix4d& a_from_b_measured,
                 double sigma,
                 Sl4Basis basis,
                 BetweenChart chart);
  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Matrix4d measured_inverse_;  // Z^-1
  double inverse_sigma_;
  Sl4Basis basis_;
  BetweenChart chart_;
};

// The first-order between error as a templated functor, for
// ceres::AutoDiffCostFunction<Sl4BetweenFunctor, 15, 16, 16> (a reference for
// tests and the benchmark).
class Sl4BetweenFunctor {
 public:
  Sl4BetweenFunctor(const Eigen::Matrix4d& a_from_b_measured,
                    double sigma,
                    Sl4Basis basis)
      : measured_inverse_(a_from_b_measured.inverse()),
        inverse_sigma_(1.0 / sigma),
        vee_(Sl4VeeMatrix(basis)) {}

  template <typename T>
  bool operator()(const T* world_from_a, const T* world_from_b, T* e) const {
    using Matrix4T = Eigen::Matrix<T, 4, 4, Eigen::RowMajor>;
    const Eigen::Map<const Matrix4T> h_a(world_from_a);
    const Eigen::Map<const Matrix4T> h_b(world_from_b);
    const Matrix4T relative =
        measured_inverse_.cast<T>() * h_a.inverse() * h_b -
        Matrix4T::Identity();
    const Eigen::Map<const Eigen::Matrix<T, 16, 1>> flat(relative.data());
    Eigen::Map<Eigen::Matrix<T, 15, 1>> residual(e);
    residual = vee_.cast<T>() * flat * T(inverse_sigma_);
    return true;
  }

 private:
  Matrix4dRowMajor measured_inverse_;
  double inverse_sigma_;
  Eigen::Matrix<double, 15, 16> vee_;
};

}  // namespace vggt_slam
