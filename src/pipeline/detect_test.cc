// RunDetect on a hand-made reconstruction whose one keyframe sees a flat
// rectangular plate in front of a wall through a known SL(4) homography, so
// that the plate's box is known analytically; test-only segmenters stand in
// for SAM 3 (one returning the plate at half resolution, one finding
// nothing).
#include "vggt_slam/pipeline/detect.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "vggt_slam/io/image.h"
#include "vggt_slam/pipeline/cache.h"
#include "vggt_slam/pipeline/keyframe_geometry.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kWidth = 160, kHeight = 120;
// The plate: pixels [kU0, kU1) x [kV0, kV1) at depth kPlateDepth, the wall
// behind it at 3.
constexpr int kU0 = 40, kU1 = 90, kV0 = 30, kV1 = 60;
constexpr double kPlateDepth = 1.5;
constexpr double kFocal = 100.0;
constexpr double kScale = 2.0;  // of the homography

Eigen::Matrix4d WorldFromNode() {
  Eigen::Matrix4d h = Eigen::Matrix4d::Identity();
  h.topLeftCorner<3, 3>() =
      kScale * Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized())
                   .toRotationMatrix();
  h.topRightCorner<3, 1>() = Eigen::Vector3d(0.4, -1.0, 2.0);
  return h;
}

Eigen::Matrix3d Intrinsics() {
  Eigen::Matrix3d k;
  k << kFocal, 0, kWidth / 2.0, 0, kFocal, kHeight / 2.0, 0, 0, 1;
  return k;
}

// OUT/cache with one submap of one frame and keyframes.json.
fs::path MakeReconstruction() {
  const fs::path out = testing::MakeTempDir("detect_unit");
  const fs::path image = out / "plate.png";
  WriteImage(image, ImageU8(kWidth, kHeight, 3, 90));
  SubmapRecord record;
  record.prediction.submap_index = 0;
  FramePrediction frame;
  frame.keyframe_index = 0;
  frame.image_name = "plate.png";
  frame.intrinsics = Intrinsics();
  frame.depth = ImageF::Constant(kHeight, kWidth, 3.0f);
  frame.depth.block(kV0, kU0, kV1 - kV0, kU1 - kU0).setConstant(kPlateDepth);
  frame.confidence = ImageF::Constant(kHeight, kWidth, 2.0f);
  record.prediction.frames.push_back(frame);
  record.frame_info.push_back({0, kWidth, kHeight});
  fs::create_directories(out / "cache");
  WriteSubmapRecord(SubmapCachePath(out / "cache", 0), record);
  KeyframeGeometry keyframe;
  keyframe.keyframe_index = 0;
  keyframe.image_name = "plate.png";
  keyframe.image_path = image;
  keyframe.submap = 0;
  keyframe.frame = 0;
  keyframe.original_width = kWidth;
  keyframe.original_height = kHeight;
  keyframe.world_from_node = WorldFromNode();
  keyframe.intrinsics = Intrinsics();
  keyframe.confidence_threshold = 1.0f;
  WriteKeyframeGeometry(KeyframeGeometryPath(out), {keyframe});
  return out;
}

// The plate as instance 0 (logits at half resolution, +-8, edges on even
// pixels so that the bilinear upsampling gives back exactly the plate),
// an instance whose score x presence is below 0.5, and a kept 1-pixel
// instance with too few points for a box.
class PlateSegmenter : public ObjectSegmenter {
 public:
  std::string Describe() const override { return "plate (test)"; }
  Segmentation Segment(const ImageU8& image, const std::string& text) override {
    EXPECT_EQ(image.width, kWidth);
    EXPECT_EQ(text, "plate");
    Segmentation out;
    out.presence = 0.8f;
    ImageF plate = ImageF::Constant(kHeight / 2, kWidth / 2, -8.0f);
    plate.block(kV0 / 2, kU0 / 2, (kV1 - kV0) / 2, (kU1 - kU0) / 2)
        .setConstant(8.0f);
    out.instances.push_back({plate, 0.9f});
    out.instances.push_back({plate, 0.6f});  // 0.48: dropped
    ImageF dot = ImageF::Constant(kHeight, kWidth, -8.0f);
    dot(5, 5) = 8.0f;
    out.instances.push_back({dot, 1.0f});
    return out;
  }
};

// Confident instances, but the concept is absent.
class AbsentSegmenter : public ObjectSegmenter {
 public:
  std::string Describe() const override { return "absent (test)"; }
  Segmentation Segment(const ImageU8&, const std::string&) override {
    Segmentation out;
    out.presence = 0.2f;
    out.instances.push_back({ImageF::Constant(kHeight, kWidth, 8.0f), 0.99f});
    return out;
  }
};

DetectOptions PlateOptions(const fs::path& reconstruction) {
  DetectOptions options;
  options.input_path = reconstruction;
  options.text = "plate";
  options.keyframes = {"plate.png"};
  return options;
}

TEST(KeepInstancesTest, ScoreTimesPresenceAboveHalfAndBilinearMasks) {
  Segmentation segmentation;
  segmentation.presence = 0.5f;
  ImageF logits(1, 2);
  logits << -1.0f, 3.0f;  // upsampled to 4 wide: -1, 0, 2, 3
  segmentation.instances.push_back({logits, 1.0f});   // 0.5: not above
  segmentation.instances.push_back({logits, 1.01f});  // kept
  const std::vector<KeptInstance> kept =
      KeepInstances(segmentation, 4, 1, InstanceFilterOptions());
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].index, 1);
  EXPECT_FLOAT_EQ(kept[0].presence, 0.5f);
  ImageF expected(1, 4);
  expected << 0, 0, 1, 1;  // sigmoid(0) = 0.5 is not above 0.5
  EXPECT_EQ(kept[0].mask, expected);
  InstanceFilterOptions bad;
  bad.mask_threshold = 1.0;
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { KeepInstances(segmentation, 4, 1, bad); }),
      "mask_threshold"));
}

TEST(RunDetectTest, PlateBoxIsTheAnalyticOneAndOutputsAreWritten) {
  const fs::path out = MakeReconstruction();
  PlateSegmenter segmenter;
  const DetectResult result = RunDetect(PlateOptions(out), segmenter);
  ASSERT_EQ(result.detections.size(), 1u);
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_TRUE(testing::Contains(result.skipped[0], "instance 2"));
  const Detection& plate = result.detections[0];
  EXPECT_EQ(plate.instance, 0);
  EXPECT_FLOAT_EQ(plate.score, 0.9f);
  EXPECT_FLOAT_EQ(plate.presence, 0.8f);
  EXPECT_EQ(plate.num_mask_pixels, (kU1 - kU0) * (kV1 - kV0));
  EXPECT_EQ(plate.num_lifted, plate.num_mask_pixels);
  EXPECT_EQ(plate.num_outliers, 0);
  // Pixel centres kU0 .. kU1-1 at depth 1.5, focal 100, scaled by 2.
  const Eigen::Matrix4d h = WorldFromNode();
  const double step = kScale * kPlateDepth / kFocal;
  EXPECT_NEAR(plate.box.extents[0], step * (kU1 - kU0 - 1), 1e-5);
  EXPECT_NEAR(plate.box.extents[1], step * (kV1 - kV0 - 1), 1e-5);
  EXPECT_NEAR(plate.box.extents[2], 0.0, 1e-5);
  const Eigen::Vector3d centre_in_cam =
      kPlateDepth *
      Eigen::Vector3d(((kU0 + kU1 - 1) / 2.0 - kWidth / 2.0) / kFocal,
                      ((kV0 + kV1 - 1) / 2.0 - kHeight / 2.0) / kFocal,
                      1.0);
  EXPECT_LT(
      (plate.box.center - (h * centre_in_cam.homogeneous()).head<3>()).norm(),
      1e-5);
  const Eigen::Matrix3d rotation = h.topLeftCorner<3, 3>() / kScale;
  EXPECT_NEAR(
      std::abs(plate.box.rotation.col(0).dot(rotation.col(0))), 1.0, 1e-6);
  EXPECT_NEAR(
      std::abs(plate.box.rotation.col(2).dot(rotation.col(2))), 1.0, 1e-6);
  EXPECT_NEAR(plate.box.rotation.determinant(), 1.0, 1e-12);

  EXPECT_EQ(result.json_path, out / "semantic" / "detections.json");
  const json written = json::parse(ReadTextFile(result.json_path));
  EXPECT_EQ(written.at("format"), "vggt-slam-detections/1");
  EXPECT_EQ(written.at("box"), "min_volume");
  ASSERT_EQ(written.at("detections").size(), 1u);
  const json& d = written.at("detections")[0];
  EXPECT_EQ(d.at("image_name"), "plate.png");
  EXPECT_EQ(d.at("num_points"), plate.points.size());
  const std::vector<double> q = d.at("quaternion_xyzw");
  const Eigen::Matrix3d from_q =
      Eigen::Quaterniond(q[3], q[0], q[1], q[2]).toRotationMatrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(d.at("rotation")[r][c].get<double>(),
                  plate.box.rotation(r, c),
                  1e-12);
      EXPECT_NEAR(from_q(r, c), plate.box.rotation(r, c), 1e-9);
    }
  }
  // Open3D reads the PLY as points (object + 8 corners) and as a line set
  // (the 12 edges).
  const testing::CommandResult open3d = testing::RunCommand(
      "/usr/bin/python3 -c \"import open3d as o3d, sys; "
      "p = o3d.io.read_point_cloud(sys.argv[1]); "
      "l = o3d.io.read_line_set(sys.argv[1]); "
      "print(len(p.points), len(l.lines))\" " +
      result.ply_path.string());
  ASSERT_EQ(open3d.exit_code, 0) << open3d.err;
  EXPECT_EQ(open3d.out, std::to_string(plate.points.size() + 8) + " 12\n");
  const ImageU8 overlay = ReadImage(result.overlay_path);
  EXPECT_EQ(overlay.width, kWidth);
  EXPECT_EQ(overlay.height, kHeight);
}

TEST(RunDetectTest, NotFoundIsAnEmptyResult) {
  const fs::path out = MakeReconstruction();
  AbsentSegmenter segmenter;
  DetectOptions options = PlateOptions(out);
  options.output_path = out / "none" / "found.json";
  const DetectResult result = RunDetect(options, segmenter);
  EXPECT_TRUE(result.detections.empty());
  EXPECT_TRUE(result.skipped.empty());
  const json written = json::parse(ReadTextFile(out / "none" / "found.json"));
  EXPECT_TRUE(written.at("detections").empty());
  EXPECT_TRUE(fs::is_regular_file(out / "none" / "found.ply"));
  EXPECT_TRUE(fs::is_regular_file(out / "none" / "found.png"));
}

TEST(RunDetectTest, BadOptionsAndReconstructionsWithoutDepthAreRefused) {
  PlateSegmenter segmenter;
  DetectOptions options = PlateOptions(testing::MakeTempDir("detect_bare"));
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { RunDetect(options, segmenter); }),
      "has no keyframe depth to lift"));
  options.keyframes.clear();
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { RunDetect(options, segmenter); }),
      "keyframes"));
  options = PlateOptions(MakeReconstruction());
  options.outliers.num_neighbors = 0;
  EXPECT_TRUE(testing::Contains(
      testing::InputErrorOf([&] { RunDetect(options, segmenter); }),
      "outliers.num_neighbors"));
}

}  // namespace
}  // namespace vggt_slam
