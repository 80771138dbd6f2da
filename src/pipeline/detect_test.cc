// RunDetect on a hand-made reconstruction whose one keyframe sees a flat
// rectangular plate in front of a wall through a known SL(4) homography, so
// that the plate's box is known analytically; test-only segmenters stand in
// for SAM 3 (one returning the plate at half resolution, one finding
// nothing).
#include "vggt_slam/pipeline/detect.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <functional>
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

// OUT/cache with one submap and keyframes.json: `views` keyframes that see
// the plate alike (plate.png, then plate_1.png, ...).
fs::path MakeReconstruction(int views = 1) {
  const fs::path out = testing::MakeTempDir("detect_unit");
  SubmapRecord record;
  record.prediction.submap_index = 0;
  std::vector<KeyframeGeometry> keyframes;
  for (int view = 0; view < views; ++view) {
    const std::string name =
        view == 0 ? "plate.png" : "plate_" + std::to_string(view) + ".png";
    WriteImage(out / name, ImageU8(kWidth, kHeight, 3, 90));
    FramePrediction frame;
    frame.keyframe_index = view;
    frame.image_name = name;
    frame.intrinsics = Intrinsics();
    frame.depth = ImageF::Constant(kHeight, kWidth, 3.0f);
    frame.depth.block(kV0, kU0, kV1 - kV0, kU1 - kU0).setConstant(kPlateDepth);
    frame.confidence = ImageF::Constant(kHeight, kWidth, 2.0f);
    record.prediction.frames.push_back(frame);
    record.frame_info.push_back({view, kWidth, kHeight});
    KeyframeGeometry keyframe;
    keyframe.keyframe_index = view;
    keyframe.image_name = name;
    keyframe.image_path = out / name;
    keyframe.submap = 0;
    keyframe.frame = view;
    keyframe.original_width = kWidth;
    keyframe.original_height = kHeight;
    keyframe.world_from_node = WorldFromNode();
    keyframe.intrinsics = Intrinsics();
    keyframe.confidence_threshold = 1.0f;
    keyframes.push_back(keyframe);
  }
  fs::create_directories(out / "cache");
  WriteSubmapRecord(SubmapCachePath(out / "cache", 0), record);
  WriteKeyframeGeometry(KeyframeGeometryPath(out), keyframes);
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

// "POINTS LINES\n" as Open3D reads a PLY: its vertices as a point cloud and
// its edge element as a line set.
std::string Open3dCounts(const fs::path& ply) {
  const testing::CommandResult open3d = testing::RunCommand(
      "/usr/bin/python3 -c \"import open3d as o3d, sys; "
      "p = o3d.io.read_point_cloud(sys.argv[1]); "
      "l = o3d.io.read_line_set(sys.argv[1]); "
      "print(len(p.points), len(l.lines))\" " +
      ply.string());
  EXPECT_EQ(open3d.exit_code, 0) << open3d.err;
  return open3d.out;
}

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
  EXPECT_EQ(Open3dCounts(result.ply_path),
            std::to_string(plate.points.size() + 8) + " 12\n");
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

// Two keyframes see the plate alike: two detections, one object whose box
// is the plate's, drawn once in the PLY.
TEST(RunDetectTest, TheSameObjectInTwoKeyframesIsMergedIntoOne) {
  const fs::path out = MakeReconstruction(2);
  PlateSegmenter segmenter;
  DetectOptions options = PlateOptions(out);
  options.keyframes = {"plate.png", "plate_1.png"};
  const DetectResult result = RunDetect(options, segmenter);
  ASSERT_EQ(result.detections.size(), 2u);
  ASSERT_EQ(result.objects.size(), 1u);
  const DetectedObject& object = result.objects[0];
  EXPECT_EQ(object.detections, (std::vector<int>{0, 1}));
  EXPECT_FLOAT_EQ(object.score, 0.9f * 0.8f);
  EXPECT_EQ(object.num_points, 2 * (kU1 - kU0) * (kV1 - kV0));
  EXPECT_LT((object.box.extents - result.detections[0].box.extents).norm(),
            1e-6);
  EXPECT_EQ(result.detections[1].object, 0);
  const json written = json::parse(ReadTextFile(result.json_path));
  ASSERT_EQ(written.at("objects").size(), 1u);
  EXPECT_EQ(written.at("objects")[0].at("image_names"),
            json({"plate.png", "plate_1.png"}));
  EXPECT_EQ(written.at("detections")[1].at("object"), 0);
  EXPECT_EQ(Open3dCounts(result.ply_path),
            std::to_string(object.num_points + 8) + " 12\n");
  EXPECT_EQ(ReadImage(result.overlay_path).height, 2 * kHeight);
}

// A detection made of the points of an axis-aligned box of `extents` at
// `center`, sampled on a grid over the faces that `faces` selects (bit f:
// face f = 2 * axis + side).
Detection CuboidDetection(const std::string& image,
                          float score,
                          const Eigen::Vector3d& center,
                          const Eigen::Vector3d& extents,
                          int faces) {
  Detection detection;
  detection.image_name = image;
  detection.score = score;
  detection.presence = 1.0f;
  constexpr int kSteps = 12;
  for (int f = 0; f < 6; ++f) {
    if (!(faces >> f & 1)) continue;
    const int axis = f / 2, u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; j <= kSteps; ++j) {
        Eigen::Vector3d local;
        local[axis] = f % 2 == 0 ? -0.5 : 0.5;
        local[u] = static_cast<double>(i) / kSteps - 0.5;
        local[v] = static_cast<double>(j) / kSteps - 0.5;
        detection.points.push_back(center + local.cwiseProduct(extents));
      }
    }
  }
  detection.box = FitBox(detection.points, BoxMethod::kMinVolume);
  return detection;
}

// A box seen from two sides in two keyframes merges, best first, into the
// whole box; a far box stays apart; an instance of the first keyframe that
// overlaps the box stays apart too (the segmenter separated it there).
TEST(MergeDetectionsTest, PartialViewsMergeAcrossKeyframesOnly) {
  const Eigen::Vector3d center(1.0, 2.0, 0.5), extents(0.6, 0.4, 0.3);
  constexpr int kFront = 1 << 0 | 1 << 2 | 1 << 4;  // the three low sides
  constexpr int kBack = 1 << 1 | 1 << 3 | 1 << 5;
  std::vector<Detection> detections = {
      CuboidDetection("a.png", 0.7f, center, extents, kFront),
      CuboidDetection("b.png", 0.9f, center, extents, kBack),
      CuboidDetection(
          "b.png", 0.8f, center + Eigen::Vector3d(3, 0, 0), extents, 63),
      CuboidDetection("a.png", 0.6f, center, 0.5 * extents, 63)};
  const std::vector<DetectedObject> objects =
      MergeDetections(&detections, BoxMethod::kMinVolume, 0.5);
  ASSERT_EQ(objects.size(), 3u);
  // Started in rank order: b's back (0.9), the far box (0.8), the inner one
  // (0.6); a's front (0.7) joined the first.
  EXPECT_EQ(objects[0].detections, (std::vector<int>{1, 0}));
  EXPECT_EQ(objects[1].detections, (std::vector<int>{2}));
  EXPECT_EQ(objects[2].detections, (std::vector<int>{3}));
  EXPECT_EQ(detections[0].object, 0);
  EXPECT_EQ(detections[3].object, 2);
  EXPECT_FLOAT_EQ(objects[0].score, 0.9f);
  EXPECT_EQ(objects[0].num_points,
            static_cast<int>(detections[0].points.size() +
                             detections[1].points.size()));
  // Each half alone spans the whole box already (its three faces meet the
  // others at the edges); the merged box is the whole box.
  EXPECT_LT((objects[0].box.center - center).norm(), 1e-9);
  Eigen::Vector3d sorted = extents;
  std::sort(sorted.data(), sorted.data() + 3, std::greater<double>());
  EXPECT_LT((objects[0].box.extents - sorted).norm(), 1e-9);
  // Views of two boxes side by side, from two keyframes, share no point.
  std::vector<Detection> apart = {
      CuboidDetection("a.png", 0.7f, center, extents, 1 << 0),
      CuboidDetection(
          "b.png", 0.9f, center + Eigen::Vector3d(0.3, 0, 0), extents, 1 << 1)};
  EXPECT_EQ(MergeDetections(&apart, BoxMethod::kMinVolume, 0.5).size(), 2u);
}

// Two views of a flat plate (0.5 m wide) whose depths disagree by 3 mm, as
// submaps' depths do: neither view's points are in the other's thin box,
// but they are within the merge's slack (1 % of 0.5 m), and the two are one
// object; 5 cm apart they are two.
TEST(MergeDetectionsTest, ViewsOfAFlatObjectMergeWithinTheSlack) {
  const Eigen::Vector3d center(0.0, 0.0, 1.0), extents(0.5, 0.4, 0.0);
  for (const double offset : {0.003, 0.05}) {
    std::vector<Detection> views = {
        CuboidDetection("a.png", 0.9f, center, extents, 1 << 4),
        CuboidDetection("b.png",
                        0.8f,
                        center + Eigen::Vector3d(0, 0, offset),
                        extents,
                        1 << 4)};
    EXPECT_EQ(FractionInside(views[0].box, views[1].points), 0.0);
    EXPECT_EQ(FractionInside(views[1].box, views[0].points), 0.0);
    const std::vector<DetectedObject> objects =
        MergeDetections(&views, BoxMethod::kMinVolume, 0.5);
    EXPECT_EQ(objects.size(), offset < 0.005 ? 1u : 2u) << offset;
  }
}

TEST(MergeDetectionsTest, OverlapOutsideZeroToOneIsRefused) {
  DetectOptions options = PlateOptions(MakeReconstruction());
  PlateSegmenter segmenter;
  for (double overlap : {0.0, 1.5}) {
    options.merge_overlap = overlap;
    EXPECT_TRUE(testing::Contains(
        testing::InputErrorOf([&] { RunDetect(options, segmenter); }),
        "--merge_overlap"));
  }
}

}  // namespace
}  // namespace vggt_slam
