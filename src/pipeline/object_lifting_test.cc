// Lifting a mask of a keyframe of a simulator reconstruction of real
// 7-Scenes frames (noise-free simulator, so the reconstruction is the
// ground truth up to a similarity): the lifted points are the export's dense
// points of those pixels, they lie on the dataset's own depth of the same
// image region (back-projected with its intrinsics and ground-truth pose,
// aligned by the keyframe trajectory), and the boxes of both sets agree.
#include "vggt_slam/pipeline/object_lifting.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <unordered_map>

#include "vggt_slam/io/ply.h"
#include "vggt_slam/objects/box.h"
#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using Points = std::vector<Eigen::Vector3d>;

fs::path SevenScenes() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

// The hand-picked region, in pixels of the 640 x 480 image: a part of the
// table top in the depth map of the keyframe below (frame 63), 1.0-1.5 m
// away, without holes or depth edges, and all confident (nearer than the
// frame's median depth, where the simulator's confidence is at its peak).
constexpr int kX0 = 460, kX1 = 600, kY0 = 200, kY1 = 300;
constexpr const char* kKeyframe = "frame-000063.color.jpg";

class ObjectLiftingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ReconstructOptions options;
    options.image_path = testing::MakeTempDir("object_lifting_in");
    for (int frame = 0; frame < 80; ++frame) {
      char name[64];
      std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
      fs::create_symlink(SevenScenes() / name, options.image_path / name);
    }
    options.output_path = testing::MakeTempDir("object_lifting_out");
    options.exports.overwrite = true;
    options.predictor = PredictorKind::kSim;
    options.sim.dataset_path = SevenScenes();
    Reconstruct(options);
    out_ = new fs::path(options.output_path);
  }
  static void TearDownTestSuite() { delete out_; }
  static fs::path* out_;
};
fs::path* ObjectLiftingTest::out_ = nullptr;

ImageF RectangleMask() {
  ImageF mask = ImageF::Zero(480, 640);
  mask.block(kY0, kX0, kY1 - kY0, kX1 - kX0).setOnes();
  return mask;
}

Eigen::Matrix4d ReadPose(const fs::path& path) {
  std::ifstream in(path);
  Eigen::Matrix4d pose;
  for (int i = 0; i < 16; ++i) in >> pose(i / 4, i % 4);
  EXPECT_TRUE(in) << path;
  return pose;
}

std::string Stem(const std::string& colour_name) {
  return colour_name.substr(
      0, colour_name.size() - std::string(".color.jpg").size());
}

// Nearest-point distance through a hash grid of `cell` sized cells
// (exact within one cell).
class NearestPoint {
 public:
  NearestPoint(const Points& points, double cell)
      : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i)
      grid_[Key(Cell(points[i]))].push_back(i);
  }
  double Distance(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    const Eigen::Vector3i c = Cell(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto found = grid_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (found == grid_.end()) continue;
          for (size_t i : found->second)
            best = std::min(best, (points_[i] - p).norm());
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (int64_t{c.x()} * 73856093) ^ (int64_t{c.y()} * 19349663) ^
           (int64_t{c.z()} * 83492791);
  }
  const Points& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> grid_;
};

Points Inliers(const Points& points) {
  const std::vector<bool> keep = InlierMask(points, OutlierOptions());
  Points kept;
  for (size_t i = 0; i < points.size(); ++i) {
    if (keep[i]) kept.push_back(points[i]);
  }
  return kept;
}

TEST_F(ObjectLiftingTest, MaskedPixelsAreTheExportsDensePoints) {
  const KeyframeLifter lifter(*out_, kKeyframe);
  const LiftedPoints lifted = lifter.Lift(RectangleMask());
  // 140 x 100 image pixels are about 113 x 82 grid pixels (518 / 640 and
  // 392 / 480), all confident.
  EXPECT_NEAR(lifted.num_mask_pixels, 113 * 82, 200);
  EXPECT_EQ(lifted.points.size(), static_cast<size_t>(lifted.num_mask_pixels));
  ASSERT_EQ(lifted.colors.size(), lifted.points.size());

  const PlyVertices ply = ReadPlyVertices(*out_ / "dense" / "points.ply");
  Points dense(ply.count);
  for (size_t i = 0; i < ply.count; ++i) {
    dense[i] = Eigen::Vector3d(
        ply.Column("x")[i], ply.Column("y")[i], ply.Column("z")[i]);
  }
  const NearestPoint nearest(dense, 0.01);
  double worst = 0.0;
  for (const Eigen::Vector3d& p : lifted.points) {
    worst = std::max(worst, nearest.Distance(p));
  }
  // The PLY holds float32 of the same points.
  EXPECT_LT(worst, 1e-5);
}

TEST_F(ObjectLiftingTest, PointsAndBoxMatchTheDatasetsDepth) {
  const std::vector<KeyframeGeometry> keyframes =
      ReadKeyframeGeometry(KeyframeGeometryPath(*out_));
  // Reconstruction frame from the dataset's world: the similarity of the
  // ground-truth camera centres onto the reconstructed ones.
  Eigen::Matrix3Xd truth(3, keyframes.size()), estimate(3, keyframes.size());
  for (size_t i = 0; i < keyframes.size(); ++i) {
    truth.col(i) =
        ReadPose(SevenScenes() / (Stem(keyframes[i].image_name) + ".pose.txt"))
            .topRightCorner<3, 1>();
    estimate.col(i) = keyframes[i].world_from_cam.translation();
  }
  const Sim3d reconstruction_from_truth =
      EstimateSimilarity(truth, estimate, true);
  double trajectory_error = 0.0;
  for (size_t i = 0; i < keyframes.size(); ++i) {
    trajectory_error = std::max(
        trajectory_error,
        (reconstruction_from_truth * truth.col(i) - estimate.col(i)).norm() /
            reconstruction_from_truth.scale);
  }
  ASSERT_LT(trajectory_error, 0.005);  // metres: the simulator is noise-free
  const Sim3d truth_from_reconstruction = reconstruction_from_truth.Inverse();

  // The dataset's depth of the region, in its world (metres); 0 and 65535
  // mark missing depth.
  const std::string stem = Stem(kKeyframe);
  const cv::Mat depth_mm = cv::imread(
      (SevenScenes() / (stem + ".depth.png")).string(), cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(depth_mm.type(), CV_16U);
  const Eigen::Matrix4d world_from_cam =
      ReadPose(SevenScenes() / (stem + ".pose.txt"));
  Points expected;
  for (int y = kY0; y < kY1; ++y) {
    for (int x = kX0; x < kX1; ++x) {
      const uint16_t mm = depth_mm.at<uint16_t>(y, x);
      if (mm == 0 || mm == 65535) continue;
      const double z = mm / 1000.0;
      const Eigen::Vector4d in_cam(
          (x - 320.0) / 585.0 * z, (y - 240.0) / 585.0 * z, z, 1.0);
      expected.push_back((world_from_cam * in_cam).head<3>());
    }
  }
  ASSERT_EQ(expected.size(), 14000u);  // every pixel has depth

  const KeyframeLifter lifter(*out_, kKeyframe);
  Points lifted;
  for (const Eigen::Vector3d& p : lifter.Lift(RectangleMask()).points) {
    lifted.push_back(truth_from_reconstruction * p);
  }
  // Every lifted point lies on the dataset's surface: the simulator samples
  // that depth at the grid pixels' rays, so distances are what the grid's
  // 1.24 px spacing leaves (a few millimetres at 1-2 m), more at depth
  // edges, plus the half-float cache (0.05 %, 1 mm at 2 m).
  const NearestPoint nearest(expected, 0.02);
  std::vector<double> distances;
  for (const Eigen::Vector3d& p : lifted)
    distances.push_back(nearest.Distance(p));
  std::sort(distances.begin(), distances.end());
  EXPECT_LT(distances[distances.size() / 2], 0.003);
  EXPECT_LT(distances[distances.size() * 95 / 100], 0.01);

  // The boxes of both sets, after the outlier rule, agree to about a grid
  // pixel at the region's depth (1.24 px x 1.2 m / 585 px = 2.5 mm) on each
  // border, plus what the sensor's noise (the dataset's patch is 3 cm
  // thick) leaves free in the box's orientation: a centimetre (measured:
  // centres 7 mm apart for min_volume, 2 mm for pca; extents within 3 mm).
  for (BoxMethod method : {BoxMethod::kMinVolume, BoxMethod::kPca}) {
    SCOPED_TRACE(BoxMethodName(method));
    const OrientedBox ours = FitBox(Inliers(lifted), method);
    const OrientedBox theirs = FitBox(Inliers(expected), method);
    EXPECT_LT((ours.center - theirs.center).norm(), 0.01);
    EXPECT_LT((ours.extents - theirs.extents).cwiseAbs().maxCoeff(), 0.01)
        << ours.extents.transpose() << " vs " << theirs.extents.transpose();
    EXPECT_GT(std::abs(ours.rotation.col(0).dot(theirs.rotation.col(0))),
              std::cos(5.0 * M_PI / 180));
  }
}

TEST_F(ObjectLiftingTest, BadNamesMasksAndMissingDepthAreRefused) {
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { KeyframeLifter(*out_, "nope.jpg"); }),
      "'nope.jpg' is not a keyframe of"));
  const std::vector<KeyframeGeometry> keyframes =
      ReadKeyframeGeometry(KeyframeGeometryPath(*out_));
  const KeyframeLifter lifter(*out_, keyframes[0].image_name);
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { lifter.Lift(ImageF::Zero(240, 320)); }),
      "masks have the image's size"));
  // A reconstruction folder without its cache.
  const fs::path bare = testing::MakeTempDir("object_lifting_bare");
  EXPECT_TRUE(testing::Contains(testing::InputErrorOf([&] {
                                  KeyframeLifter(bare, keyframes[0].image_name);
                                }),
                                "has no keyframe depth to lift"));
}

}  // namespace
}  // namespace vggt_slam
