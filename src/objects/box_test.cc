// Boxes of synthetic point sets with known boxes: rotated cuboids with
// outliers, flat patches, degenerate sets; the minimum-volume box against
// the PCA box and Open3D's oriented box (an independent implementation).
#include "vggt_slam/objects/box.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using Points = std::vector<Eigen::Vector3d>;

Eigen::Matrix3d RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> normal;
  return Eigen::Quaterniond(
             normal(*rng), normal(*rng), normal(*rng), normal(*rng))
      .normalized()
      .toRotationMatrix();
}

// `count` points uniform on the surface of the box (what depth sees).
Points SampleSurface(const OrientedBox& box, int count, std::mt19937* rng) {
  const Eigen::Vector3d& e = box.extents;
  const double areas[3] = {e[1] * e[2], e[0] * e[2], e[0] * e[1]};
  std::discrete_distribution<int> face(
      {areas[0], areas[0], areas[1], areas[1], areas[2], areas[2]});
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  Points points;
  for (int i = 0; i < count; ++i) {
    const int f = face(*rng);
    Eigen::Vector3d local(unit(*rng), unit(*rng), unit(*rng));
    local[f / 2] = f % 2 == 0 ? -0.5 : 0.5;
    points.push_back(box.center + box.rotation * local.cwiseProduct(e));
  }
  return points;
}

bool IsProperRotation(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 1e-9 &&
         std::abs(r.determinant() - 1.0) < 1e-9;
}

// Every point inside the box, to `slack`.
bool Holds(const OrientedBox& box, const Points& points, double slack) {
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d local = box.rotation.transpose() * (p - box.center);
    if ((local.cwiseAbs() - 0.5 * box.extents).maxCoeff() > slack) {
      return false;
    }
  }
  return true;
}

void ExpectSameBox(const OrientedBox& fitted,
                   const OrientedBox& truth,
                   double tolerance_m,
                   double tolerance_deg) {
  EXPECT_TRUE(IsProperRotation(fitted.rotation)) << fitted.rotation;
  EXPECT_LT((fitted.center - truth.center).norm(), tolerance_m);
  EXPECT_LT((fitted.extents - truth.extents).cwiseAbs().maxCoeff(), tolerance_m)
      << fitted.extents.transpose();
  for (int axis = 0; axis < 3; ++axis) {
    const double cosine =
        std::abs(fitted.rotation.col(axis).dot(truth.rotation.col(axis)));
    EXPECT_GT(cosine, std::cos(tolerance_deg * M_PI / 180.0)) << axis;
  }
}

TEST(InlierMaskTest, DropsInjectedOutliersAndKeepsTheCuboid) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 3; ++trial) {
    OrientedBox truth;
    truth.center = Eigen::Vector3d(1.0, -2.0, 3.0) * trial;
    truth.rotation = RandomRotation(&rng);
    truth.extents = Eigen::Vector3d(0.6, 0.35, 0.2);
    Points points = SampleSurface(truth, 3000, &rng);
    const size_t num_inliers = points.size();
    // Sparse stray points 0.4-1 m from the centre (flying pixels, mask
    // bleed onto a far background).
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> radius(0.4, 1.0);
    for (int i = 0; i < 100; ++i) {
      const Eigen::Vector3d direction =
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      points.push_back(truth.center + radius(rng) * direction);
    }
    const std::vector<bool> keep = InlierMask(points, OutlierOptions());
    size_t inliers_kept = 0, outliers_kept = 0;
    Points kept;
    for (size_t i = 0; i < points.size(); ++i) {
      if (!keep[i]) continue;
      (i < num_inliers ? inliers_kept : outliers_kept) += 1;
      kept.push_back(points[i]);
    }
    EXPECT_EQ(outliers_kept, 0u);
    EXPECT_GE(inliers_kept, num_inliers * 99 / 100);
    // Without the outlier rule the box is far too large.
    EXPECT_GT(FitMinVolumeBox(points).Volume(), 2.0 * truth.Volume());
    // 3000 samples leave gaps of about a millimetre at the faces. PCA's
    // axes follow the sampling's chance asymmetries (about a degree here),
    // which widens its box by that angle times the other extents.
    {
      SCOPED_TRACE("min_volume");
      ExpectSameBox(FitMinVolumeBox(kept), truth, 0.005, 0.5);
    }
    {
      SCOPED_TRACE("pca");
      ExpectSameBox(FitPcaBox(kept), truth, 0.02, 3.0);
    }
  }
}

TEST(InlierMaskTest, DisabledOrTooFewPointsKeepsAll) {
  const Points points{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {50, 50, 50}};
  OutlierOptions options;
  EXPECT_EQ(InlierMask(points, options), std::vector<bool>(4, true));
  options.num_neighbors = 2;
  options.enabled = false;
  EXPECT_EQ(InlierMask(points, options), std::vector<bool>(4, true));
  options.enabled = true;
  EXPECT_EQ(InlierMask(points, options).back(), false);
}

// A depth map samples a plane on a regular grid: every spread but the
// border's is the same (MAD 0), and the border must stay.
TEST(InlierMaskTest, KeepsTheBorderOfARegularGrid) {
  Points points;
  for (int v = 0; v < 30; ++v) {
    for (int u = 0; u < 50; ++u) points.emplace_back(0.01 * u, 0.01 * v, 1.0);
  }
  const std::vector<bool> keep = InlierMask(points, OutlierOptions());
  EXPECT_EQ(std::count(keep.begin(), keep.end(), true), 1500);
  points.emplace_back(0.25, 0.15, 1.1);  // 10 cm off the plane
  EXPECT_FALSE(InlierMask(points, OutlierOptions()).back());
}

TEST(OutlierOptionsTest, CheckNamesTheOption) {
  OutlierOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  options.num_neighbors = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(testing::Contains(why, "num_neighbors")) << why;
  options = OutlierOptions();
  options.mad_factor = -1.0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(testing::Contains(why, "mad_factor")) << why;
  options = OutlierOptions();
  options.min_ratio = 0.5;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_TRUE(testing::Contains(why, "min_ratio")) << why;
}

// PCA axes follow the mass of the points, so a blob inside a cuboid tilts
// them; the cuboid's 8 corners make the cuboid itself the smallest box.
TEST(FitMinVolumeBoxTest, FindsTheCuboidWherePcaIsTilted) {
  std::mt19937 rng(2);
  OrientedBox truth;
  truth.center = Eigen::Vector3d(0.3, 0.1, -1.0);
  truth.rotation = RandomRotation(&rng);
  truth.extents = Eigen::Vector3d(1.0, 0.7, 0.4);
  Points points;
  for (const Eigen::Vector3d& corner : truth.Corners())
    points.push_back(corner);
  // A thin rod from one corner region towards the opposite one.
  std::uniform_real_distribution<double> along(-0.4, 0.4);
  std::normal_distribution<double> across(0.0, 0.01);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d local =
        along(rng) * Eigen::Vector3d(0.9, 0.6, 0.3) +
        Eigen::Vector3d(across(rng), across(rng), across(rng));
    points.push_back(truth.center + truth.rotation * local);
  }
  const OrientedBox pca = FitPcaBox(points);
  const OrientedBox best = FitMinVolumeBox(points);
  EXPECT_GT(pca.Volume(), 1.2 * truth.Volume());
  EXPECT_NEAR(best.Volume(), truth.Volume(), 1e-9);
  ExpectSameBox(best, truth, 1e-9, 1e-6);
  EXPECT_TRUE(Holds(pca, points, 1e-12));
  EXPECT_TRUE(Holds(best, points, 1e-12));
}

TEST(FitBoxTest, FlatPatchHasOneNearZeroExtent) {
  std::mt19937 rng(3);
  OrientedBox truth;
  truth.center = Eigen::Vector3d(2.0, 1.0, 0.5);
  truth.rotation = RandomRotation(&rng);
  truth.extents = Eigen::Vector3d(0.5, 0.3, 0.0);
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  for (double thickness : {0.0, 0.002}) {
    std::normal_distribution<double> noise(0.0, thickness / 4);
    Points points;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d local(
          unit(rng) * 0.5, unit(rng) * 0.3, thickness > 0 ? noise(rng) : 0.0);
      points.push_back(truth.center + truth.rotation * local);
    }
    for (BoxMethod method : {BoxMethod::kMinVolume, BoxMethod::kPca}) {
      const OrientedBox box = FitBox(points, method);
      SCOPED_TRACE(std::string(BoxMethodName(method)) + " thickness " +
                   std::to_string(thickness));
      EXPECT_LE(box.extents[2], thickness == 0.0 ? 1e-9 : 2 * thickness);
      ExpectSameBox(box, truth, thickness + 0.01, 2.0);
    }
  }
}

TEST(FitBoxTest, TooFewAndDegenerateSetsAreRefused) {
  const Points three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const Points line{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}, {4, 4, 4}};
  const Points same(6, Eigen::Vector3d(1, 2, 3));
  for (BoxMethod method : {BoxMethod::kMinVolume, BoxMethod::kPca}) {
    EXPECT_TRUE(
        testing::Contains(testing::InputErrorOf([&] { FitBox(three, method); }),
                          "a box needs at least 4 points, got 3"));
    EXPECT_TRUE(testing::Contains(
        testing::InputErrorOf([&] { FitBox(line, method); }), "degenerate"));
    EXPECT_TRUE(testing::Contains(
        testing::InputErrorOf([&] { FitBox(same, method); }), "degenerate"));
  }
}

TEST(ParseBoxMethodTest, NamesRoundTripAndUnknownIsRefused) {
  for (BoxMethod method : {BoxMethod::kMinVolume, BoxMethod::kPca}) {
    EXPECT_EQ(ParseBoxMethod(BoxMethodName(method)), method);
  }
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([] { ParseBoxMethod("aabb"); }), "--box"));
}

// A rotated, off-centre box: its own surface samples and corners are inside
// (faces included), points beyond a face along each axis are not, and a set
// of which a known share lies beyond gives that share.
TEST(FractionInsideTest, CountsFacesAsInsideAndPointsBeyondAsOutside) {
  std::mt19937 rng(11);
  OrientedBox box;
  box.center = Eigen::Vector3d(0.3, -1.2, 2.0);
  box.rotation = RandomRotation(&rng);
  box.extents = Eigen::Vector3d(0.8, 0.5, 0.2);
  Points points = SampleSurface(box, 300, &rng);
  for (const Eigen::Vector3d& corner : box.Corners()) points.push_back(corner);
  EXPECT_EQ(FractionInside(box, points), 1.0);
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d beyond =
        box.center + box.rotation.col(axis) * (0.5 * box.extents[axis] + 1e-3);
    EXPECT_FALSE(box.Contains(beyond)) << axis;
    EXPECT_TRUE(box.Contains(beyond, 2e-3)) << axis;
  }
  Points outside;
  for (const Eigen::Vector3d& p : points) {
    outside.push_back(p + box.rotation.col(1) * box.extents[1] * 1.5);
  }
  Points mixed(points.begin(), points.begin() + 100);
  mixed.insert(mixed.end(), outside.begin(), outside.begin() + 300);
  EXPECT_DOUBLE_EQ(FractionInside(box, mixed), 0.25);
  EXPECT_EQ(FractionInside(box, {}), 0.0);
}

// Random anisotropic sets: both boxes hold every point with a proper
// rotation, and the minimum-volume box is no larger than the PCA box or
// Open3D's oriented box (run through its Python bindings).
TEST(FitMinVolumeBoxTest, NoLargerThanPcaOrOpen3d) {
  std::mt19937 rng(4);
  const fs::path dir = testing::MakeTempDir("box_open3d");
  std::vector<double> volumes;
  std::string command =
      "/usr/bin/python3 " +
      (testing::SourceDir() / "tests/scripts/open3d_obb_volume.py").string();
  for (int set = 0; set < 20; ++set) {
    const Eigen::Matrix3d rotation = RandomRotation(&rng);
    const Eigen::Vector3d scale(1.0 + set % 3, 0.5 + 0.1 * (set % 5), 0.2);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    Points points;
    for (int i = 0; i < 50 + 30 * set; ++i) {
      const Eigen::Vector3d local =
          set % 2 == 0
              ? Eigen::Vector3d(normal(rng), normal(rng), normal(rng))
              : Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng));
      points.push_back(rotation * local.cwiseProduct(scale));
    }
    const OrientedBox pca = FitPcaBox(points);
    const OrientedBox best = FitMinVolumeBox(points);
    EXPECT_TRUE(IsProperRotation(pca.rotation)) << set;
    EXPECT_TRUE(IsProperRotation(best.rotation)) << set;
    EXPECT_TRUE(Holds(pca, points, 1e-12)) << set;
    EXPECT_TRUE(Holds(best, points, 1e-12)) << set;
    EXPECT_LE(best.Volume(), pca.Volume() * (1 + 1e-12)) << set;
    volumes.push_back(best.Volume());
    const fs::path path = dir / ("set_" + std::to_string(set) + ".txt");
    WriteFileAtomically(path, [&](std::ostream& out) {
      out.precision(17);
      for (const Eigen::Vector3d& p : points) {
        out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
      }
    });
    command += " " + path.string();
  }
  const testing::CommandResult result = testing::RunCommand(command);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::istringstream lines(result.out);
  for (size_t set = 0; set < volumes.size(); ++set) {
    double open3d = 0.0;
    ASSERT_TRUE(lines >> open3d) << result.out;
    EXPECT_LE(volumes[set], open3d * (1 + 1e-9)) << set;
  }
}

}  // namespace
}  // namespace vggt_slam
