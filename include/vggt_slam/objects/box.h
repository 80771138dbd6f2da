// Oriented 3-D boxes of object points (METHOD.md §7, docs/detection.md): a
// statistical outlier rule, the PCA box of the released code (but always a
// proper rotation) and a minimum-volume box. Units are those of the points
// (the reconstruction's); nothing here knows cameras or masks.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace vggt_slam {

// An oriented box: the points it holds are center + rotation * p with
// |p_i| <= extents_i / 2.
struct OrientedBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // Columns are the box axes in the points' frame, ordered by decreasing
  // extent; always a proper rotation (orthonormal, det = +1).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();  // full side lengths

  double Volume() const { return extents.prod(); }
  // Whether `point` lies in the box or within `slack` of it (per axis).
  bool Contains(const Eigen::Vector3d& point, double slack = 0.0) const;
  // Corner i has the sign (-1 for bit clear, +1 for bit set) of bit a along
  // axis a.
  std::array<Eigen::Vector3d, 8> Corners() const;
  // The 12 edges as pairs of corner indices.
  static const std::array<std::array<int, 2>, 12>& Edges();
};

enum class BoxMethod {
  kMinVolume,  // --box min_volume (default)
  kPca,        // --box pca (the released code's box, made a rotation)
};
// "min_volume" or "pca"; throws InputError naming --box otherwise.
BoxMethod ParseBoxMethod(const std::string& name);
const char* BoxMethodName(BoxMethod method);

// Statistical outlier removal: a point is an outlier when the mean distance
// to its `num_neighbors` nearest neighbours (its spread) exceeds
//   max(median + mad_factor * 1.4826 * MAD, min_ratio * median)
// of the spreads of all points (the MAD scaled to a Gaussian's sigma).
// Median and MAD rather than mean and standard deviation (Open3D's and PCL's
// rule) because the outliers themselves inflate the standard deviation, and
// mask bleed at depth edges can be a good share of an object's pixels. The
// floor keeps a surface's border: depth maps sample surfaces on nearly
// regular grids, where the MAD is close to 0 while the border and corner
// pixels, seeing a half or a quarter neighbourhood, have 1.3-1.6 times the
// median spread; stray points have many times it.
struct OutlierOptions {
  int num_neighbors = 16;   // k of the k nearest neighbours
  double mad_factor = 3.0;  // c; 3 sigma keeps 99.7 % of Gaussian inliers
  double min_ratio = 2.0;   // spreads below this times the median are kept
  bool enabled = true;      // false keeps every point

  bool Check(std::string* why) const;
};

// Which of `points` pass the rule (all when disabled or when there are no
// more points than num_neighbors). Exact k nearest neighbours (a k-d tree).
std::vector<bool> InlierMask(const std::vector<Eigen::Vector3d>& points,
                             const OutlierOptions& options);

// The PCA box: axes are the eigenvectors of the points' covariance (the
// third one flipped if needed so that det = +1), extents the span of the
// points along each axis, centre the middle of those spans. Throws
// InputError for fewer than 4 points or points that span less than a plane
// (coincident or collinear).
OrientedBox FitPcaBox(const std::vector<Eigen::Vector3d>& points);

// A minimum-volume box. Candidate box normals are the facet normals of the
// points' convex hull (Qhull) and the three PCA axes; for each, the points
// are projected onto the perpendicular plane and the minimum-area rectangle
// of their 2-D hull is found exactly (one side lies on a hull edge), so the
// result is the smallest box with one face parallel to a hull facet or
// perpendicular to a PCA axis. That is the exact optimum whenever the
// optimal box has a face flush with a hull facet (most shapes: cuboids,
// prisms, dense samples of solids), and never larger than the PCA box. A
// planar set (no 3-D hull) is searched over the PCA axes, the plane's normal
// among them, and gets a box whose third extent is its thickness (near 0).
// Throws as FitPcaBox.
OrientedBox FitMinVolumeBox(const std::vector<Eigen::Vector3d>& points);

OrientedBox FitBox(const std::vector<Eigen::Vector3d>& points,
                   BoxMethod method);

// The share of `points` inside `box` or within `slack` of it (Contains, with
// 1e-9 of the box's largest extent added so that points on a fitted box's
// faces count); 0 for no points.
double FractionInside(const OrientedBox& box,
                      const std::vector<Eigen::Vector3d>& points,
                      double slack = 0.0);

}  // namespace vggt_slam
