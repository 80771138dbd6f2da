#include "vggt_slam/objects/box.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <set>
#include <tuple>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/statistics.h"

extern "C" {
#include "libqhull_r/qhull_ra.h"
}

namespace vggt_slam {
namespace {

using Points = std::vector<Eigen::Vector3d>;

// A set whose smallest standard deviation is below this fraction of its
// largest is planar: Qhull cannot build its 3-D hull, and every box of it
// has volume ~0, so volumes cannot rank candidates. Not smaller: an exactly
// planar set's third deviation comes out of the eigen solver at ~1e-8 of
// the first (the square root of a double's rounding).
constexpr double kFlatRatio = 1e-6;

// A static k-d tree over the points (median splits on the widest axis,
// leaves of up to kLeafSize points), for exact k-nearest-neighbour queries.
class KdTree {
 public:
  explicit KdTree(const Points& points)
      : points_(points), order_(points.size()), axis_(points.size(), 0) {
    std::iota(order_.begin(), order_.end(), 0);
    Build(0, static_cast<int>(order_.size()));
  }

  // Mean distance from point `index` to its k nearest other points.
  double MeanNeighbourDistance(int index, int k) const {
    std::vector<double> nearest;  // squared distances, ascending, at most k
    nearest.reserve(k + 1);
    Search(0, static_cast<int>(order_.size()), index, k, &nearest);
    double sum = 0.0;
    for (double d2 : nearest) sum += std::sqrt(d2);
    return sum / static_cast<double>(nearest.size());
  }

 private:
  static constexpr int kLeafSize = 8;

  void Build(int lo, int hi) {
    if (hi - lo <= kLeafSize) return;
    Eigen::Vector3d low = points_[order_[lo]];
    Eigen::Vector3d high = low;
    for (int i = lo + 1; i < hi; ++i) {
      low = low.cwiseMin(points_[order_[i]]);
      high = high.cwiseMax(points_[order_[i]]);
    }
    int axis = 0;
    (high - low).maxCoeff(&axis);
    const int mid = lo + (hi - lo) / 2;
    std::nth_element(
        order_.begin() + lo,
        order_.begin() + mid,
        order_.begin() + hi,
        [&](int a, int b) { return points_[a][axis] < points_[b][axis]; });
    axis_[mid] = axis;
    Build(lo, mid);
    Build(mid + 1, hi);
  }

  static void Offer(double d2, int k, std::vector<double>* nearest) {
    if (static_cast<int>(nearest->size()) == k) {
      if (d2 >= nearest->back()) return;
      nearest->pop_back();
    }
    nearest->insert(std::upper_bound(nearest->begin(), nearest->end(), d2), d2);
  }

  void Search(
      int lo, int hi, int query, int k, std::vector<double>* nearest) const {
    const Eigen::Vector3d& q = points_[query];
    if (hi - lo <= kLeafSize) {
      for (int i = lo; i < hi; ++i) {
        if (order_[i] != query) {
          Offer((points_[order_[i]] - q).squaredNorm(), k, nearest);
        }
      }
      return;
    }
    const int mid = lo + (hi - lo) / 2;
    const int here = order_[mid];
    if (here != query) Offer((points_[here] - q).squaredNorm(), k, nearest);
    const double diff = q[axis_[mid]] - points_[here][axis_[mid]];
    const bool left_first = diff < 0.0;
    Search(left_first ? lo : mid + 1, left_first ? mid : hi, query, k, nearest);
    if (static_cast<int>(nearest->size()) < k ||
        diff * diff < nearest->back()) {
      Search(
          left_first ? mid + 1 : lo, left_first ? hi : mid, query, k, nearest);
    }
  }

  const Points& points_;
  std::vector<int> order_;
  std::vector<int> axis_;  // split axis of the node stored at each position
};

// Eigenvectors of the covariance as columns, by decreasing variance, and
// the standard deviations along them.
void PrincipalAxes(const Points& points,
                   Eigen::Matrix3d* axes,
                   Eigen::Vector3d* sigma) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) {
    covariance += (p - mean) * (p - mean).transpose();
  }
  covariance /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  for (int i = 0; i < 3; ++i) {
    axes->col(i) = solver.eigenvectors().col(2 - i);
    (*sigma)[i] = std::sqrt(std::max(0.0, solver.eigenvalues()[2 - i]));
  }
}

// Refuses what no box can describe; returns the principal axes.
Eigen::Matrix3d CheckedPrincipalAxes(const Points& points,
                                     Eigen::Vector3d* sigma) {
  if (points.size() < 4) {
    VGGT_SLAM_THROW_INPUT("a box needs at least 4 points, got "
                          << points.size());
  }
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) VGGT_SLAM_THROW_INPUT("a box point is not finite");
  }
  Eigen::Matrix3d axes;
  PrincipalAxes(points, &axes, sigma);
  if (!((*sigma)[1] > kFlatRatio * (*sigma)[0])) {
    VGGT_SLAM_THROW_INPUT("the " << points.size()
                                 << " box points are degenerate (coincident "
                                    "or on one line); a box needs a plane");
  }
  return axes;
}

// The box with the given orthonormal axes (columns) that holds the points:
// spans along each axis, axes sorted by decreasing extent, det = +1.
OrientedBox BoxOnAxes(const Points& points, const Eigen::Matrix3d& axes) {
  Eigen::Vector3d low = axes.transpose() * points.front();
  Eigen::Vector3d high = low;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d local = axes.transpose() * p;
    low = low.cwiseMin(local);
    high = high.cwiseMax(local);
  }
  const Eigen::Vector3d extents = high - low;
  std::array<int, 3> order{0, 1, 2};
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return extents[a] > extents[b];
  });
  OrientedBox box;
  box.center = axes * (0.5 * (low + high));
  for (int i = 0; i < 3; ++i) {
    box.rotation.col(i) = axes.col(order[i]);
    box.extents[i] = extents[order[i]];
  }
  // The released code keeps whatever handedness the eigen solver returns.
  if (box.rotation.determinant() < 0.0) box.rotation.col(2) *= -1.0;
  return box;
}

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Andrew's monotone chain, counter-clockwise, without collinear points.
std::vector<Eigen::Vector2d> ConvexHull2d(std::vector<Eigen::Vector2d> pts) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (pts.size() < 3) return pts;
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 &&
           Cross2(hull[k - 1] - hull[k - 2], pts[i] - hull[k - 2]) <= 0)
      --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower &&
           Cross2(hull[k - 1] - hull[k - 2], pts[i] - hull[k - 2]) <= 0)
      --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  return hull;
}

// The direction of one side of the minimum-area rectangle holding `pts`
// (a rectangle of least area has a side on a hull edge), and that area, by
// rotating calipers: the extreme vertices along and across each edge in
// turn only move forward around the hull.
Eigen::Vector2d MinAreaRectangleSide(const std::vector<Eigen::Vector2d>& pts,
                                     double* area) {
  const std::vector<Eigen::Vector2d> hull = ConvexHull2d(pts);
  *area = 0.0;
  if (hull.size() < 2) return Eigen::Vector2d::UnitX();
  if (hull.size() == 2) return (hull[1] - hull[0]).normalized();
  const size_t m = hull.size();
  const auto at = [&](size_t i) -> const Eigen::Vector2d& {
    return hull[i % m];
  };
  // Advances `index` while the next vertex is at least as far along `d`.
  const auto advance = [&](size_t* index, const Eigen::Vector2d& d) {
    for (size_t steps = 0;
         steps < m && d.dot(at(*index + 1)) >= d.dot(at(*index));
         ++steps) {
      ++*index;
    }
  };
  Eigen::Vector2d best_side = Eigen::Vector2d::UnitX();
  double best = std::numeric_limits<double>::infinity();
  size_t far = 1, right = 1, left = 1;
  for (size_t i = 0; i < m; ++i) {
    const Eigen::Vector2d side = (at(i + 1) - at(i)).normalized();
    const Eigen::Vector2d inward(-side.y(), side.x());  // the hull is CCW
    advance(&far, inward);
    advance(&right, side);
    if (i == 0) left = far;  // the far side lies between right and left
    advance(&left, -side);
    const double candidate = (side.dot(at(right)) - side.dot(at(left))) *
                             (inward.dot(at(far)) - inward.dot(at(i)));
    if (candidate < best) {
      best = candidate;
      best_side = side;
    }
  }
  *area = best;
  return best_side;
}

// The axes of the smallest box with one axis along the unit `normal`.
Eigen::Matrix3d AxesAroundNormal(const Points& points,
                                 const Eigen::Vector3d& normal,
                                 double* volume) {
  const Eigen::Vector3d a = normal.unitOrthogonal();
  const Eigen::Vector3d b = normal.cross(a);
  std::vector<Eigen::Vector2d> flat;
  flat.reserve(points.size());
  double low = std::numeric_limits<double>::infinity();
  double high = -low;
  for (const Eigen::Vector3d& p : points) {
    flat.emplace_back(a.dot(p), b.dot(p));
    low = std::min(low, normal.dot(p));
    high = std::max(high, normal.dot(p));
  }
  double area = 0.0;
  const Eigen::Vector2d side = MinAreaRectangleSide(flat, &area);
  *volume = area * (high - low);
  Eigen::Matrix3d axes;
  axes.col(0) = side.x() * a + side.y() * b;
  axes.col(1) = normal.cross(axes.col(0));
  axes.col(2) = normal;
  return axes;
}

// n or -n, whichever has its first non-zero coordinate positive: a box axis
// has no sign.
Eigen::Vector3d SignCanonical(const Eigen::Vector3d& n) {
  for (int i = 0; i < 3; ++i) {
    if (n[i] != 0.0) return n[i] > 0.0 ? n : Eigen::Vector3d(-n);
  }
  return n;
}

// Facet normals and vertices of the 3-D convex hull; false when Qhull
// refuses the set (it is then planar within its precision).
bool ConvexHull3d(const Points& points,
                  std::vector<Eigen::Vector3d>* normals,
                  Points* vertices) {
  std::vector<coordT> coordinates;
  coordinates.reserve(3 * points.size());
  for (const Eigen::Vector3d& p : points) {
    coordinates.insert(coordinates.end(), {p.x(), p.y(), p.z()});
  }
  // Qhull reports precision problems on its error stream; the caller falls
  // back instead.
  FILE* quiet = std::fopen("/dev/null", "w");
  qhT qh_storage;
  qhT* qh = &qh_storage;
  qh_zero(qh, quiet);
  char command[] = "qhull Qt";
  const int failed = qh_new_qhull(qh,
                                  3,
                                  static_cast<int>(points.size()),
                                  coordinates.data(),
                                  False,
                                  command,
                                  nullptr,
                                  quiet);
  if (!failed) {
    facetT* facet = nullptr;
    FORALLfacets {
      normals->emplace_back(
          facet->normal[0], facet->normal[1], facet->normal[2]);
    }
    vertexT* vertex = nullptr;
    FORALLvertices {
      vertices->emplace_back(
          vertex->point[0], vertex->point[1], vertex->point[2]);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int still_long = 0, total_long = 0;
  qh_memfreeshort(qh, &still_long, &total_long);
  if (quiet != nullptr) std::fclose(quiet);
  return !failed;
}

}  // namespace

std::array<Eigen::Vector3d, 8> OrientedBox::Corners() const {
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    Eigen::Vector3d local;
    for (int axis = 0; axis < 3; ++axis) {
      local[axis] = ((i >> axis) & 1 ? 0.5 : -0.5) * extents[axis];
    }
    corners[i] = center + rotation * local;
  }
  return corners;
}

bool OrientedBox::Contains(const Eigen::Vector3d& point, double slack) const {
  const Eigen::Vector3d local = rotation.transpose() * (point - center);
  return ((local.cwiseAbs() - 0.5 * extents).array() <= slack).all();
}

const std::array<std::array<int, 2>, 12>& OrientedBox::Edges() {
  // Corners differing in one bit.
  static const std::array<std::array<int, 2>, 12> edges{{{0, 1},
                                                         {2, 3},
                                                         {4, 5},
                                                         {6, 7},
                                                         {0, 2},
                                                         {1, 3},
                                                         {4, 6},
                                                         {5, 7},
                                                         {0, 4},
                                                         {1, 5},
                                                         {2, 6},
                                                         {3, 7}}};
  return edges;
}

BoxMethod ParseBoxMethod(const std::string& name) {
  if (name == "min_volume") return BoxMethod::kMinVolume;
  if (name == "pca") return BoxMethod::kPca;
  VGGT_SLAM_THROW_INPUT("--box: unknown value '"
                        << name << "'; valid: min_volume, pca");
}

const char* BoxMethodName(BoxMethod method) {
  return method == BoxMethod::kPca ? "pca" : "min_volume";
}

bool OutlierOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION(num_neighbors >= 1, num_neighbors, ">= 1");
  VGGT_SLAM_CHECK_OPTION(
      std::isfinite(mad_factor) && mad_factor > 0.0, mad_factor, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      std::isfinite(min_ratio) && min_ratio >= 1.0, min_ratio, ">= 1");
  return true;
}

std::vector<bool> InlierMask(const Points& points,
                             const OutlierOptions& options) {
  std::string why;
  VGGT_SLAM_CHECK(options.Check(&why), why);
  std::vector<bool> keep(points.size(), true);
  if (!options.enabled ||
      static_cast<int>(points.size()) <= options.num_neighbors) {
    return keep;
  }
  const KdTree tree(points);
  std::vector<double> spread(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    spread[i] =
        tree.MeanNeighbourDistance(static_cast<int>(i), options.num_neighbors);
  }
  const double median = Median(spread);
  std::vector<double> deviation(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    deviation[i] = std::abs(spread[i] - median);
  }
  const double limit = std::max(
      median + options.mad_factor * 1.4826 * Median(std::move(deviation)),
      options.min_ratio * median);
  for (size_t i = 0; i < points.size(); ++i) keep[i] = spread[i] <= limit;
  return keep;
}

OrientedBox FitPcaBox(const Points& points) {
  Eigen::Vector3d sigma;
  return BoxOnAxes(points, CheckedPrincipalAxes(points, &sigma));
}

OrientedBox FitMinVolumeBox(const Points& points) {
  Eigen::Vector3d sigma;
  const Eigen::Matrix3d pca = CheckedPrincipalAxes(points, &sigma);
  std::vector<Eigen::Vector3d> normals{pca.col(2), pca.col(0), pca.col(1)};
  Points hull;
  const Points* candidates_of = &points;
  if (sigma[2] > kFlatRatio * sigma[0] &&
      ConvexHull3d(points, &normals, &hull)) {
    candidates_of = &hull;
  } else {
    // Planar: only the plane's normal ranks boxes by their in-plane area.
    normals.resize(1);
  }
  // Triangulated coplanar facets repeat a normal: try each once (to 1e-6).
  std::set<std::tuple<long long, long long, long long>> tried;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d best_axes = pca;
  for (Eigen::Vector3d normal : normals) {
    normal.normalize();
    const Eigen::Vector3d key = 1e6 * SignCanonical(normal);
    if (!tried
             .emplace(std::llround(key.x()),
                      std::llround(key.y()),
                      std::llround(key.z()))
             .second) {
      continue;
    }
    double volume = 0.0;
    const Eigen::Matrix3d axes =
        AxesAroundNormal(*candidates_of, normal, &volume);
    if (volume < best) {
      best = volume;
      best_axes = axes;
    }
  }
  return BoxOnAxes(points, best_axes);
}

OrientedBox FitBox(const Points& points, BoxMethod method) {
  return method == BoxMethod::kPca ? FitPcaBox(points)
                                   : FitMinVolumeBox(points);
}

double FractionInside(const OrientedBox& box,
                      const Points& points,
                      double slack) {
  if (points.empty()) return 0.0;
  const double tolerance = slack + 1e-9 * box.extents.maxCoeff();
  const auto inside =
      std::count_if(points.begin(), points.end(), [&](const auto& point) {
        return box.Contains(point, tolerance);
      });
  return static_cast<double>(inside) / static_cast<double>(points.size());
}

}  // namespace vggt_slam
