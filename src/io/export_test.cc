#include "vggt_slam/io/export.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <set>

#include "vggt_slam/io/colmap_model.h"
#include "vggt_slam/io/dense_map.h"
#include "vggt_slam/io/ply.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// An analytic scene: a back wall, a floor and a box face in front of the
// wall, all rectangles. Rays are cast exactly, so every depth is known.
struct Rectangle {
  Eigen::Vector3d normal;  // unit
  double offset;           // normal . X = offset
  Eigen::Vector3d min, max;
  bool confident;  // the floor is marked unconfident
};

// Plane offsets avoid multiples of the voxel and checker sizes, so that no
// surface lies on a cell boundary.
constexpr double kWallZ = 4.013;
constexpr double kFloorY = 1.193;
constexpr double kBoxZ = 2.507;

const std::vector<Rectangle>& Scene() {
  static const std::vector<Rectangle> scene = {
      {{0, 0, 1}, kWallZ, {-6, -3, kWallZ}, {6, kFloorY, kWallZ}, true},
      {{0, 1, 0}, kFloorY, {-6, kFloorY, 0}, {6, kFloorY, kWallZ}, false},
      {{0, 0, 1}, kBoxZ, {-0.5, -0.3, kBoxZ}, {0.5, 0.6, kBoxZ}, true}};
  return scene;
}

// Distance to the nearest rectangle's plane among those that contain X.
double DistanceToScene(const Eigen::Vector3d& x, bool* on_floor = nullptr) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < Scene().size(); ++i) {
    const Rectangle& r = Scene()[i];
    const double distance = std::abs(r.normal.dot(x) - r.offset);
    if (distance < best) {
      best = distance;
      if (on_floor) *on_floor = i == 1;
    }
  }
  return best;
}

// Checkerboard colour of a world point, 10 cm squares, shifted so that no
// plane or camera row lies on a square's edge.
std::array<uint8_t, 3> ColourAt(const Eigen::Vector3d& x) {
  const long parity = std::lround(std::floor(x.x() * 10 + 0.37) +
                                  std::floor(x.y() * 10 + 0.37) +
                                  std::floor(x.z() * 10 + 0.37));
  return parity % 2 == 0 ? std::array<uint8_t, 3>{200, 40, 10}
                         : std::array<uint8_t, 3>{20, 90, 250};
}

Rigid3d CameraPose(int index) {
  Rigid3d world_from_cam = Rigid3d::Identity();
  world_from_cam.linear() =
      Eigen::AngleAxisd(0.03 * index - 0.15, Eigen::Vector3d::UnitY())
          .toRotationMatrix();
  world_from_cam.translation() = Eigen::Vector3d(-0.6 + 0.1 * index, -0.1, 0.0);
  return world_from_cam;
}

// A keyframe with its maps, as the export's caller reads them.
struct SceneFrame {
  ExportCamera camera;
  ExportMaps maps;
};

// Frame `index` of a 640x480 camera in the network's 518x392 grid.
SceneFrame MakeFrame(int index) {
  SceneFrame scene_frame;
  ExportCamera& camera = scene_frame.camera;
  camera.image_name = "rgb/" + std::to_string(1000 + index) + ".png";
  camera.timestamp_s = 1000.0 + 0.5 * index;
  camera.original_width = 640;
  camera.original_height = 480;
  camera.world_from_cam = CameraPose(index);
  camera.intrinsics << 420.0 + index, 0.0, 259.0, 0.0, 421.0 + index, 196.0,
      0.0, 0.0, 1.0;
  camera.confidence_threshold = 1.0f;
  ExportMaps& frame = scene_frame.maps;
  const int width = 518;
  const int height = 392;
  frame.depth = ImageF::Zero(height, width);
  frame.confidence = ImageF::Zero(height, width);
  frame.rgb.resize(static_cast<size_t>(width) * height * 3);
  const Eigen::Matrix3d k_inv = camera.intrinsics.inverse();
  const Eigen::Vector3d centre = camera.world_from_cam.translation();
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector3d ray = camera.world_from_cam.linear() *
                                  (k_inv * Eigen::Vector3d(col, row, 1));
      double best = std::numeric_limits<double>::infinity();
      bool confident = false;
      for (const Rectangle& r : Scene()) {
        const double t = (r.offset - r.normal.dot(centre)) / r.normal.dot(ray);
        if (!(t > 0) || t >= best) continue;
        const Eigen::Vector3d hit = centre + t * ray;
        if ((hit.array() < r.min.array() - 1e-9).any() ||
            (hit.array() > r.max.array() + 1e-9).any()) {
          continue;
        }
        best = t;
        confident = r.confident;
      }
      if (!std::isfinite(best)) continue;
      frame.depth(row, col) = static_cast<float>(best);
      frame.confidence(row, col) = confident ? 3.0f : 0.5f;
      const std::array<uint8_t, 3> colour = ColourAt(centre + best * ray);
      for (int c = 0; c < 3; ++c) {
        frame.rgb[(static_cast<size_t>(row) * width + col) * 3 + c] = colour[c];
      }
    }
  }
  return scene_frame;
}

const std::vector<SceneFrame>& SceneFrames() {
  static const std::vector<SceneFrame> frames = [] {
    std::vector<SceneFrame> result;
    for (int i = 0; i < 12; ++i) result.push_back(MakeFrame(i));
    return result;
  }();
  return frames;
}

// The export input of `frames`, whose maps are copied out on demand. Each
// index the export asks for is appended to `requests` when given.
ExportInput InputOf(std::vector<SceneFrame> frames,
                    std::shared_ptr<std::vector<size_t>> requests = nullptr) {
  const auto held =
      std::make_shared<const std::vector<SceneFrame>>(std::move(frames));
  ExportInput input;
  for (const SceneFrame& frame : *held) input.cameras.push_back(frame.camera);
  input.load_maps = [held, requests](size_t index) {
    if (requests != nullptr) requests->push_back(index);
    return held->at(index).maps;
  };
  return input;
}

const ExportInput& SceneInput() {
  static const ExportInput input = InputOf(SceneFrames());
  return input;
}

size_t CountConfident(const std::vector<SceneFrame>& frames) {
  size_t count = 0;
  for (const SceneFrame& frame : frames) {
    count +=
        ((frame.maps.depth.array() > 0) &&
         (frame.maps.confidence.array() > frame.camera.confidence_threshold))
            .count();
  }
  return count;
}

Eigen::Vector2d ProjectPinhole(const ColmapModel& model,
                               const ColmapImage& image,
                               const Eigen::Vector3d& world) {
  const ColmapCamera& camera = model.cameras.at(image.camera_id);
  const Eigen::Vector3d in_cam = image.CamFromWorld() * world;
  return {camera.params[0] * in_cam.x() / in_cam.z() + camera.params[2],
          camera.params[1] * in_cam.y() / in_cam.z() + camera.params[3]};
}

TEST(Export, OptionsCheckNamesTheBadFlag) {
  ExportOptions options;
  std::string why;
  EXPECT_TRUE(options.Check(&why)) << why;
  // The first rule that fails is reported, with the flag and the bad value.
  options.voxel_size = -1;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("--voxel_size must be >= 0"), std::string::npos) << why;
  EXPECT_NE(why.find("(got -1)"), std::string::npos) << why;
  options = ExportOptions();
  options.max_sparse_points = 0;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_NE(why.find("--max_sparse_points must be >= 1 (got 0)"),
            std::string::npos)
      << why;
  options = ExportOptions();
  options.trajectory_format = TrajectoryFormat::kSevenScenes;
  EXPECT_FALSE(options.Check(&why));
}

TEST(Export, CamerasUndoTheResizeAtTheOriginalResolution) {
  const SparseExport sparse = BuildSparseExport(SceneInput(), ExportOptions());
  ASSERT_EQ(sparse.model.cameras.size(), 12u);
  const double sx = 518.0 / 640.0;
  const double sy = 392.0 / 480.0;
  for (int i = 0; i < 12; ++i) {
    const ColmapCamera& camera = sparse.model.cameras.at(i + 1);
    EXPECT_EQ(camera.model, ColmapCameraModel::kPinhole);
    EXPECT_EQ(camera.width, 640u);
    EXPECT_EQ(camera.height, 480u);
    EXPECT_NEAR(camera.params[0], (420.0 + i) / sx, 1e-9);
    EXPECT_NEAR(camera.params[1], (421.0 + i) / sy, 1e-9);
    EXPECT_NEAR(camera.params[2], 259.5 / sx, 1e-9);
    EXPECT_NEAR(camera.params[3], 196.5 / sy, 1e-9);
    const ColmapCamera& grid = sparse.grid_model.cameras.at(i + 1);
    EXPECT_EQ(grid.width, 518u);
    EXPECT_EQ(grid.params,
              (std::vector<double>{420.0 + i, 421.0 + i, 259, 196}));
    EXPECT_EQ(sparse.model.images.at(i + 1).name,
              SceneInput().cameras[i].image_name);
  }
}

TEST(Export, SparseTracksAreConsistentAndOnTheSurface) {
  const SparseExport sparse = BuildSparseExport(SceneInput(), ExportOptions());
  const ColmapModel& model = sparse.model;
  model.Validate();
  ASSERT_GT(model.points3D.size(), 500u);
  EXPECT_GT(model.MeanTrackLength(), 4.0);
  for (const auto& [id, point] : model.points3D) {
    ASSERT_GE(point.track.size(), 2u);
    bool on_floor = false;
    // Exact depth: the averaged back-projections agree up to the depth
    // interpolation between pixel centres (nearest pixel next to the
    // unconfident floor).
    EXPECT_LT(DistanceToScene(point.xyz, &on_floor), 2e-4);
    EXPECT_FALSE(on_floor) << "unconfident pixels must not seed points";
    EXPECT_LT(point.error, 1e-2);
    EXPECT_EQ(point.rgb, ColourAt(point.xyz)) << point.xyz.transpose();
    for (const ColmapTrackElement& element : point.track) {
      const ColmapImage& image = model.images.at(element.image_id);
      const ColmapPoint2D& observation = image.points2D.at(element.point2D_idx);
      EXPECT_EQ(observation.point3D_id, id);
      EXPECT_LT(
          (ProjectPinhole(model, image, point.xyz) - observation.xy).norm(),
          1e-2);
      // Visible, not occluded: the frame's own depth along that pixel
      // agrees with the point.
      const ExportMaps& frame = SceneFrames()[element.image_id - 1].maps;
      const ColmapImage& grid_image =
          sparse.grid_model.images.at(element.image_id);
      const Eigen::Vector2d uv = grid_image.points2D[element.point2D_idx].xy;
      const double depth = (image.CamFromWorld() * point.xyz).z();
      EXPECT_NEAR(frame.depth(std::lround(uv.y()), std::lround(uv.x())),
                  depth,
                  0.03 * depth);
    }
  }
  // The grid model holds the same tracks in grid pixels.
  ASSERT_EQ(sparse.grid_model.points3D.size(), model.points3D.size());
  for (const auto& [id, image] : model.images) {
    EXPECT_FALSE(image.points2D.empty()) << image.name;
    EXPECT_EQ(sparse.grid_model.images.at(id).points2D.size(),
              image.points2D.size());
  }
}

// True when the segment from `from` to `to` crosses the box face.
bool BoxBlocks(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Rectangle& box = Scene()[2];
  const double t = (box.offset - from.z()) / (to.z() - from.z());
  if (!(t > 0 && t < 1)) return false;
  const Eigen::Vector3d hit = from + t * (to - from);
  return (hit.array() >= box.min.array()).all() &&
         (hit.array() <= box.max.array()).all();
}

TEST(Export, TracksSkipOccludedViewsAndKeepVisibleOnes) {
  const SparseExport sparse = BuildSparseExport(SceneInput(), ExportOptions());
  size_t occluded = 0;
  size_t visible = 0;
  size_t observed_visible = 0;
  for (const auto& [id, point] : sparse.model.points3D) {
    if (std::abs(point.xyz.z() - kWallZ) > 1e-3) continue;  // wall points only
    std::set<uint32_t> in_track;
    for (const ColmapTrackElement& element : point.track) {
      in_track.insert(element.image_id);
    }
    for (const auto& [image_id, image] : sparse.grid_model.images) {
      const ExportCamera& frame = SceneInput().cameras[image_id - 1];
      const Eigen::Vector3d in_cam = image.CamFromWorld() * point.xyz;
      const Eigen::Vector3d pixel = frame.intrinsics * in_cam;
      const Eigen::Vector2d uv = pixel.head<2>() / pixel.z();
      // Two pixels inside the grid, so rounding cannot leave it.
      if (!(uv.x() > 2 && uv.y() > 2 && uv.x() < 515 && uv.y() < 389)) continue;
      if (BoxBlocks(frame.world_from_cam.translation(), point.xyz)) {
        ++occluded;
        EXPECT_EQ(in_track.count(image_id), 0u)
            << "point " << id << " observed through the box in " << image.name;
      } else {
        ++visible;
        observed_visible += in_track.count(image_id);
      }
    }
  }
  EXPECT_GT(occluded, 50u);
  // A few visible views fall next to the box's silhouette, where the
  // rounded pixel lands on the box.
  EXPECT_GT(observed_visible, visible * 98 / 100);
}

TEST(Export, CapIsExactAndSingleCameraSharesOne) {
  ExportOptions options;
  options.max_sparse_points = 123;
  options.single_camera = true;
  const SparseExport sparse = BuildSparseExport(SceneInput(), options);
  EXPECT_EQ(sparse.model.points3D.size(), 123u);
  sparse.model.Validate();
  ASSERT_EQ(sparse.model.cameras.size(), 1u);
  // The median of fx over 420..431 is 425.5.
  EXPECT_NEAR(
      sparse.model.cameras.at(1).params[0], 425.5 / (518.0 / 640.0), 1e-9);
  size_t observed = 0;
  for (const auto& [id, image] : sparse.model.images) {
    EXPECT_EQ(image.camera_id, 1u);
    observed += image.points2D.size();
  }
  EXPECT_EQ(observed, sparse.model.NumObservations());
}

TEST(Export, WritesTheLayoutAndNothingElse) {
  const fs::path output = testing::MakeTempDir("export_layout") / "out";
  ExportOptions options;
  options.export_mvs = true;
  const ExportSummary summary = Export(SceneInput(), options, output);
  EXPECT_TRUE(fs::exists(output / "sparse/0/cameras.bin"));
  EXPECT_TRUE(fs::exists(output / "sparse/0/images.bin"));
  EXPECT_TRUE(fs::exists(output / "sparse/0/points3D.bin"));
  EXPECT_TRUE(fs::exists(output / "dense/points.ply"));
  EXPECT_TRUE(fs::exists(output / "trajectory_tum.txt"));
  EXPECT_TRUE(fs::exists(output / "mvs/sparse/cameras.bin"));
  EXPECT_TRUE(fs::exists(output / "mvs/stereo/fusion.cfg"));
  EXPECT_TRUE(fs::exists(output / "mvs/stereo/patch-match.cfg"));
  for (const auto& entry : fs::recursive_directory_iterator(output)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos)
        << entry.path();
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(output / "sparse"),
                          fs::directory_iterator()),
            1);

  const ColmapModel model = ReadColmapModel(output / "sparse/0");
  EXPECT_EQ(model.points3D.size(), summary.num_points3D);
  EXPECT_EQ(model.NumObservations(), summary.num_observations);
  EXPECT_EQ(summary.num_images, 12u);

  const Trajectory trajectory =
      ReadTumTrajectory(output / "trajectory_tum.txt");
  ASSERT_EQ(trajectory.size(), 12u);
  for (size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(trajectory.timestamps_s[i], SceneInput().cameras[i].timestamp_s);
    EXPECT_LT((trajectory.world_from_cam[i].matrix() -
               SceneInput().cameras[i].world_from_cam.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }

  const std::vector<std::string> fusion =
      ReadLines(output / "mvs/stereo/fusion.cfg");
  ASSERT_EQ(fusion.size(), 12u);
  EXPECT_EQ(fusion[3], SceneInput().cameras[3].image_name);
  const std::vector<std::string> patch_match =
      ReadLines(output / "mvs/stereo/patch-match.cfg");
  ASSERT_EQ(patch_match.size(), 24u);
  EXPECT_EQ(patch_match[1], "__auto__, 20");
}

TEST(Export, DensePlyHoldsEveryConfidentPixel) {
  const fs::path output = testing::MakeTempDir("export_dense") / "out";
  const ExportSummary summary = Export(SceneInput(), ExportOptions(), output);
  const size_t expected = CountConfident(SceneFrames());
  EXPECT_EQ(summary.num_dense_points, expected);
  const PlyVertices vertices = ReadPlyVertices(output / "dense/points.ply");
  ASSERT_EQ(vertices.count, expected);
  size_t on_floor = 0;
  for (size_t v = 0; v < vertices.count; v += 97) {
    const Eigen::Vector3d x(vertices.Column("x")[v],
                            vertices.Column("y")[v],
                            vertices.Column("z")[v]);
    bool floor = false;
    EXPECT_LT(DistanceToScene(x, &floor), 1e-5 * (1 + x.norm()));
    on_floor += floor;
    EXPECT_EQ(vertices.Column("confidence")[v], 3.0);
  }
  EXPECT_EQ(on_floor, 0u);
}

TEST(Export, VoxelDownsamplingKeepsOnePointPerVoxel) {
  const fs::path output = testing::MakeTempDir("export_voxel") / "out";
  ExportOptions options;
  options.voxel_size = 0.05;
  const ExportSummary summary = Export(SceneInput(), options, output);
  const PlyVertices vertices = ReadPlyVertices(output / "dense/points.ply");
  ASSERT_EQ(vertices.count, summary.num_dense_points);
  // The occupied voxels of every confident pixel's point.
  const auto key = [](const Eigen::Vector3d& x) {
    return std::array<long, 3>{std::lround(std::floor(x.x() / 0.05)),
                               std::lround(std::floor(x.y() / 0.05)),
                               std::lround(std::floor(x.z() / 0.05))};
  };
  std::set<std::array<long, 3>> occupied;
  for (const auto& [camera, frame] : SceneFrames()) {
    const Eigen::Matrix3d k_inv = camera.intrinsics.inverse();
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (!(frame.confidence(row, col) > camera.confidence_threshold))
          continue;
        occupied.insert(key(camera.world_from_cam *
                            (static_cast<double>(frame.depth(row, col)) *
                             (k_inv * Eigen::Vector3d(col, row, 1.0)))));
      }
    }
  }
  EXPECT_EQ(vertices.count, occupied.size());
  // A voxel is convex, so each centroid lies in its own voxel (up to the
  // float rounding of points on a voxel face).
  std::set<std::array<long, 3>> written;
  for (size_t v = 0; v < vertices.count; ++v) {
    written.insert(key(Eigen::Vector3d(vertices.Column("x")[v],
                                       vertices.Column("y")[v],
                                       vertices.Column("z")[v])));
  }
  EXPECT_GT(written.size(), vertices.count * 999 / 1000);
}

TEST(Export, MvsMapsHoldTheConfidentDepth) {
  const fs::path output = testing::MakeTempDir("export_mvs") / "out";
  ExportOptions options;
  options.export_mvs = true;
  Export(SceneInput(), options, output);
  const auto& [camera, frame] = SceneFrames()[5];
  const fs::path stem = output / "mvs/stereo";
  const DenseMap depth = ReadColmapDenseMap(
      stem / "depth_maps" / (camera.image_name + ".geometric.bin"));
  const DenseMap normals = ReadColmapDenseMap(
      stem / "normal_maps" / (camera.image_name + ".geometric.bin"));
  ASSERT_EQ(depth.width, 518);
  ASSERT_EQ(depth.height, 392);
  ASSERT_EQ(normals.channels, 3);
  size_t with_depth = 0;
  for (int row = 0; row < 392; row += 7) {
    for (int col = 0; col < 518; col += 7) {
      const bool confident =
          frame.confidence(row, col) > camera.confidence_threshold;
      if (!confident) {
        EXPECT_EQ(depth.at(row, col), 0.0f);
        continue;
      }
      if (depth.at(row, col) == 0.0f) continue;  // depth edges
      ++with_depth;
      EXPECT_EQ(depth.at(row, col), frame.depth(row, col));
      const Eigen::Vector3d n(normals.at(row, col, 0),
                              normals.at(row, col, 1),
                              normals.at(row, col, 2));
      EXPECT_NEAR(n.norm(), 1.0, 1e-5);
    }
  }
  EXPECT_GT(with_depth, 2000u);
  EXPECT_TRUE(fs::exists(output / "mvs/images" / camera.image_name));
}

TEST(Export, KittiTrajectoryReplacesTumOnOverwrite) {
  const fs::path output = testing::MakeTempDir("export_kitti") / "out";
  Export(SceneInput(), ExportOptions(), output);
  ExportOptions options;
  options.trajectory_format = TrajectoryFormat::kKitti;
  options.overwrite = true;
  Export(SceneInput(), options, output);
  EXPECT_FALSE(fs::exists(output / "trajectory_tum.txt"));
  const Trajectory trajectory =
      ReadKittiTrajectory(output / "trajectory_kitti.txt");
  EXPECT_EQ(trajectory.size(), 12u);
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Export, ReadsEachKeyframeOnceInOrder) {
  const auto requests = std::make_shared<std::vector<size_t>>();
  ExportOptions options;
  options.export_mvs = true;
  options.track_window_keyframes = 3;
  Export(InputOf(SceneFrames(), requests),
         options,
         testing::MakeTempDir("export_order") / "out");
  std::vector<size_t> expected(SceneFrames().size());
  for (size_t i = 0; i < expected.size(); ++i) expected[i] = i;
  EXPECT_EQ(*requests, expected);
}

// Dense points and MVS maps of a keyframe depend on that keyframe alone, so
// the streamed export of all keyframes must hold exactly what exports of
// each keyframe alone hold, concatenated in keyframe order under one header.
TEST(Export, StreamedOutputsAreThoseOfSingleKeyframeExports) {
  const fs::path dir = testing::MakeTempDir("export_concat");
  ExportOptions options;
  options.export_mvs = true;
  // A window smaller than the sequence, so that keyframes leave it.
  options.track_window_keyframes = 2;
  const ExportSummary all = Export(SceneInput(), options, dir / "all");
  const std::string ply = ReadBytes(dir / "all/dense/points.ply");
  const std::string header = PointCloudPlyHeader(all.num_dense_points);
  ASSERT_EQ(ply.compare(0, header.size(), header), 0);
  EXPECT_EQ(ply.size() - header.size(), all.num_dense_points * 19)
      << "the header's vertex count must match the records";
  std::string bodies;
  for (size_t i = 0; i < SceneFrames().size(); ++i) {
    const fs::path one = dir / std::to_string(i);
    const ExportSummary single =
        Export(InputOf({SceneFrames()[i]}), options, one);
    const std::string single_ply = ReadBytes(one / "dense/points.ply");
    bodies +=
        single_ply.substr(PointCloudPlyHeader(single.num_dense_points).size());
    const std::string& name = SceneFrames()[i].camera.image_name;
    for (const std::string& file :
         {"images/" + name,
          "stereo/depth_maps/" + name + ".geometric.bin",
          "stereo/normal_maps/" + name + ".geometric.bin"}) {
      EXPECT_EQ(ReadBytes(dir / "all/mvs" / file),
                ReadBytes(one / "mvs" / file))
          << file;
    }
  }
  EXPECT_EQ(ply.substr(header.size()), bodies);
}

// The tracks wait on disk until their number is known; the capped model must
// be the uniform subsample of the uncapped one, point for point.
TEST(Export, CappedModelIsTheUniformSubsampleOfTheFullOne) {
  const SparseExport full = BuildSparseExport(SceneInput(), ExportOptions());
  const size_t count = full.model.points3D.size();
  ExportOptions options;
  options.max_sparse_points = static_cast<int>(count / 7);
  const size_t limit = static_cast<size_t>(options.max_sparse_points);
  const SparseExport capped = BuildSparseExport(SceneInput(), options);
  ASSERT_EQ(capped.model.points3D.size(), limit);
  uint64_t kept_id = 0;
  for (size_t k = 0; k < count; ++k) {
    if ((k + 1) * limit / count == k * limit / count) continue;
    const ColmapPoint3D& expected = full.model.points3D.at(k + 1);
    const ColmapPoint3D& point = capped.model.points3D.at(++kept_id);
    EXPECT_EQ(point.xyz, expected.xyz) << k;
    EXPECT_EQ(point.rgb, expected.rgb) << k;
    EXPECT_EQ(point.error, expected.error) << k;
    ASSERT_EQ(point.track.size(), expected.track.size()) << k;
    for (size_t t = 0; t < point.track.size(); ++t) {
      const uint32_t image_id = point.track[t].image_id;
      EXPECT_EQ(image_id, expected.track[t].image_id);
      EXPECT_EQ(capped.model.images.at(image_id)
                    .points2D[point.track[t].point2D_idx]
                    .xy,
                full.model.images.at(image_id)
                    .points2D[expected.track[t].point2D_idx]
                    .xy);
    }
  }
  EXPECT_EQ(kept_id, limit);
}

// ------------------------------------------------------------- bad inputs --

std::string ExportError(const ExportInput& input,
                        const ExportOptions& options,
                        const fs::path& output) {
  try {
    Export(input, options, output);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(Export, NonEmptyFolderNeedsOverwrite) {
  const fs::path output = testing::MakeTempDir("export_nonempty");
  WriteFileAtomically(output / "notes.txt",
                      [](std::ostream& out) { out << "x"; });
  const std::string error = ExportError(SceneInput(), ExportOptions(), output);
  EXPECT_NE(error.find("not empty"), std::string::npos) << error;
  EXPECT_NE(error.find("--overwrite"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(output / "sparse"));
  ExportOptions options;
  options.overwrite = true;
  Export(SceneInput(), options, output);
  EXPECT_TRUE(fs::exists(output / "notes.txt"))
      << "only our outputs are replaced";
  EXPECT_TRUE(fs::exists(output / "sparse/0/points3D.bin"));
}

TEST(Export, UnwritableFolderIsRefused) {
  const fs::path dir = testing::MakeTempDir("export_unwritable");
  WriteFileAtomically(dir / "file", [](std::ostream& out) { out << "x"; });
  // Below a regular file, and inside /proc: neither can hold a folder, even
  // for root.
  for (const fs::path& output :
       {dir / "file" / "out", fs::path("/proc/vggt_slam_export_test")}) {
    const std::string error =
        ExportError(SceneInput(), ExportOptions(), output);
    EXPECT_NE(error.find(output.string()), std::string::npos) << error;
  }
}

TEST(Export, NonFinitePoseOrPointNamesTheFrame) {
  const fs::path dir = testing::MakeTempDir("export_nan");
  ExportInput input = SceneInput();
  input.cameras[7].world_from_cam.translation().x() =
      std::numeric_limits<double>::quiet_NaN();
  std::string error = ExportError(input, ExportOptions(), dir / "a");
  EXPECT_NE(error.find("frame 7 (rgb/1007.png)"), std::string::npos) << error;
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;

  std::vector<SceneFrame> frames = SceneFrames();
  frames[4].maps.depth(10, 20) = std::numeric_limits<float>::infinity();
  error = ExportError(InputOf(frames), ExportOptions(), dir / "b");
  EXPECT_NE(error.find("frame 4 (rgb/1004.png)"), std::string::npos) << error;
  EXPECT_NE(error.find("(20, 10)"), std::string::npos) << error;
  // Found while streaming, after frames 0-3 were read: nothing is left.
  EXPECT_TRUE(fs::is_empty(dir / "b")) << "nothing may be written";

  input = SceneInput();
  input.cameras[2].world_from_cam.linear() *= 1.1;
  error = ExportError(input, ExportOptions(), dir / "c");
  EXPECT_NE(error.find("frame 2"), std::string::npos) << error;
  EXPECT_NE(error.find("rigid"), std::string::npos) << error;
}

TEST(Export, OtherBadInputsNameTheFrame) {
  const fs::path dir = testing::MakeTempDir("export_bad");
  ExportInput input = SceneInput();
  input.cameras[1].image_name = "my image.png";
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "a").find("whitespace"),
            std::string::npos);
  input = SceneInput();
  input.cameras[3].image_name = input.cameras[2].image_name;
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "b").find("frame 3"),
            std::string::npos);
  input = SceneInput();
  input.cameras[0].original_width = 700;
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "c").find("518x"),
            std::string::npos);
  std::vector<SceneFrame> frames = SceneFrames();
  frames[6].maps.rgb.clear();
  ExportOptions mvs;
  mvs.export_mvs = true;
  EXPECT_NE(ExportError(InputOf(frames), mvs, dir / "d").find("frame 6"),
            std::string::npos);
  EXPECT_TRUE(fs::is_empty(dir / "d")) << "the staged workspace is removed";
  input = SceneInput();
  input.cameras[8].image_name = "rgb/1008.notanimage";
  EXPECT_NE(ExportError(input, mvs, dir / "f").find("frame 8"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "f" / "sparse")) << "refused before writing";
  EXPECT_NE(ExportError(ExportInput(), ExportOptions(), dir / "e")
                .find("no keyframes"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
