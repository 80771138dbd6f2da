// SL(4): real 4x4 matrices with unit determinant, the group of the back end's
// nodes (METHOD.md §4). A node's H maps homogeneous points of its camera into
// the world: X_w ~ H [X_cam; 1]. Projective matrices are only defined up to
// scale; SL(4) fixes the scale by det H = 1 (positive determinant only: a
// homography with det <= 0 reverses orientation and has no SL(4) member).
//
// Tangent vectors are 15-vectors of coordinates in one of two bases of the Lie
// algebra sl(4) (traceless 4x4 matrices), selected by `Sl4Basis`.
// Matrices are flattened row-major wherever a 16-vector appears (Ceres'
// parameter blocks, the 16x15 hat matrix), matching GTSAM's vec convention.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

using Vector15d = Eigen::Matrix<double, 15, 1>;
using Matrix4dRowMajor = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;

enum class Sl4Basis {
  // Current GTSAM (default): orthonormal under the Frobenius product.
  // 0-5: (E_ij - E_ji)/sqrt2, 6-11: (E_ij + E_ji)/sqrt2 for
  // (i,j) = (1,2),(1,3),(1,4),(2,3),(2,4),(3,4) (1-based); 12: diag(1,-1,0,0)/
  // sqrt2, 13: diag(1,1,-2,0)/sqrt6, 14: diag(1,1,1,-3)/sqrt12.
  kOrthonormal,
  // GTSAM before January 2026 (probably what the paper's numbers used): the
  // 12 off-diagonal E_ij in row-major order, then diag(1,-1,0,0),
  // diag(0,1,-1,0), diag(0,0,1,-1).
  kLegacy,
};

// "orthonormal" / "legacy".
const char* Sl4BasisName(Sl4Basis basis);
// Inverse of Sl4BasisName; throws InputError naming `option` otherwise.
Sl4Basis ParseSl4Basis(const std::string& name, const std::string& option);

// xi -> xi^, a traceless 4x4 matrix.
Eigen::Matrix4d Sl4Hat(const Vector15d& xi,
                       Sl4Basis basis = Sl4Basis::kOrthonormal);

// Coordinates of a 4x4 matrix. Vee(Hat(xi)) = xi in both bases. For a matrix
// with a trace the bases differ: the orthonormal Vee is the Frobenius
// projection onto sl(4) (the multiple of I is dropped); the legacy Vee reads
// the off-diagonals and, for the diagonal, A00, A00 + A11 and -A33, exactly as
// GTSAM's pre-2026 code.
Vector15d Sl4Vee(const Eigen::Matrix4d& matrix,
                 Sl4Basis basis = Sl4Basis::kOrthonormal);

// Linear maps behind Hat and Vee: rowmajor_vec(Hat(xi)) = HatMatrix * xi and
// Vee(A) = VeeMatrix * rowmajor_vec(A).
const Eigen::Matrix<double, 16, 15>& Sl4HatMatrix(Sl4Basis basis);
const Eigen::Matrix<double, 15, 16>& Sl4VeeMatrix(Sl4Basis basis);

// Group exponential exp(xi^) (Eigen's MatrixFunctions), renormalised to unit
// determinant against round-off.
Eigen::Matrix4d Sl4Exp(const Vector15d& xi,
                       Sl4Basis basis = Sl4Basis::kOrthonormal);
// Principal matrix logarithm, Vee(log H). Defined for H without eigenvalues
// on the closed negative real axis; throws InputError naming `context` when
// the result is not finite.
Vector15d Sl4Log(const Eigen::Matrix4d& world_from_node,
                 Sl4Basis basis = Sl4Basis::kOrthonormal,
                 const std::string& context = "SL(4) logarithm");

// M / |det M|^(1/4). Throws InputError naming `context` (e.g. "submap 3,
// frame 0") when det M <= 0 or M is not finite, saying what would be valid.
Eigen::Matrix4d NormalizeSl4(const Eigen::Matrix4d& matrix,
                             const std::string& context);
// As NormalizeSl4 but reports failure instead of throwing.
bool TryNormalizeSl4(const Eigen::Matrix4d& matrix, Eigen::Matrix4d* result);

// The optimiser's retraction (METHOD.md §4, GTSAM's chart):
// H (+) xi = H (I + xi^) / det(I + xi^)^(1/4), and H Exp(xi) when
// det(I + xi^) <= 0, with xi first shortened to norm 10 if longer (so that
// Exp cannot overflow). Always finite: returns H itself for a non-finite xi.
Eigen::Matrix4d Sl4Retract(const Eigen::Matrix4d& world_from_node,
                           const Vector15d& xi,
                           Sl4Basis basis = Sl4Basis::kOrthonormal);

// Local coordinates that invert Sl4Retract exactly: with M = H_a^-1 H_b (any
// positive scale), xi = Vee(4 M / tr(M) - I), the unique traceless xi with
// I + xi^ proportional to M. Retract(H_a, Local(H_a, H_b)) = H_b whenever
// tr(H_a^-1 H_b) > 0, and Local(H, Retract(H, xi)) = xi whenever
// det(I + xi^) > 0. Outside that region (far from H_a) it returns Log(M).
// (METHOD.md writes Vee(M - I), which is this only to first order.)
Vector15d Sl4LocalCoordinates(const Eigen::Matrix4d& world_from_a,
                              const Eigen::Matrix4d& world_from_b,
                              Sl4Basis basis = Sl4Basis::kOrthonormal);

// SE(3) and Sim(3) as SL(4) members.
// [R t; 0 1] (det 1 already).
Eigen::Matrix4d Sl4FromRigid(const Rigid3d& transform);
// [sR t; 0 1] / s^(3/4). Throws InputError naming `context` when s <= 0.
Eigen::Matrix4d Sl4FromSim3(const Sim3d& transform, const std::string& context);
// The similarity of H when H is one up to scale (H33 != 0); the rotation is
// the nearest proper rotation of the top-left block. Throws InputError naming
// `context` when H33 is zero or the top-left block has det <= 0.
Sim3d Sim3FromSl4(const Eigen::Matrix4d& matrix, const std::string& context);

}  // namespace vggt_slam
