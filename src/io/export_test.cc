#include "vggt_slam/io/export.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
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

// Frame `index` of a 640x480 camera in the network's 518x392 grid.
ExportFrame MakeFrame(int index) {
  ExportFrame frame;
  frame.image_name = "rgb/" + std::to_string(1000 + index) + ".png";
  frame.timestamp_s = 1000.0 + 0.5 * index;
  frame.original_width = 640;
  frame.original_height = 480;
  frame.world_from_cam = CameraPose(index);
  frame.intrinsics << 420.0 + index, 0.0, 259.0, 0.0, 421.0 + index, 196.0, 0.0,
      0.0, 1.0;
  const int width = 518;
  const int height = 392;
  frame.depth = ImageF::Zero(height, width);
  frame.confidence = ImageF::Zero(height, width);
  frame.confidence_threshold = 1.0f;
  frame.rgb.resize(static_cast<size_t>(width) * height * 3);
  const Eigen::Matrix3d k_inv = frame.intrinsics.inverse();
  const Eigen::Vector3d centre = frame.world_from_cam.translation();
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector3d ray = frame.world_from_cam.linear() *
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
  return frame;
}

const ExportInput& SceneInput() {
  static const ExportInput input = [] {
    ExportInput result;
    for (int i = 0; i < 12; ++i) result.frames.push_back(MakeFrame(i));
    return result;
  }();
  return input;
}

size_t CountConfident(const ExportInput& input) {
  size_t count = 0;
  for (const ExportFrame& frame : input.frames) {
    count += ((frame.depth.array() > 0) &&
              (frame.confidence.array() > frame.confidence_threshold))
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
              SceneInput().frames[i].image_name);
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
      const ExportFrame& frame = SceneInput().frames[element.image_id - 1];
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
      const ExportFrame& frame = SceneInput().frames[image_id - 1];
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
    EXPECT_EQ(trajectory.timestamps_s[i], SceneInput().frames[i].timestamp_s);
    EXPECT_LT((trajectory.world_from_cam[i].matrix() -
               SceneInput().frames[i].world_from_cam.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }

  const std::vector<std::string> fusion =
      ReadLines(output / "mvs/stereo/fusion.cfg");
  ASSERT_EQ(fusion.size(), 12u);
  EXPECT_EQ(fusion[3], SceneInput().frames[3].image_name);
  const std::vector<std::string> patch_match =
      ReadLines(output / "mvs/stereo/patch-match.cfg");
  ASSERT_EQ(patch_match.size(), 24u);
  EXPECT_EQ(patch_match[1], "__auto__, 20");
}

TEST(Export, DensePlyHoldsEveryConfidentPixel) {
  const fs::path output = testing::MakeTempDir("export_dense") / "out";
  const ExportSummary summary = Export(SceneInput(), ExportOptions(), output);
  const size_t expected = CountConfident(SceneInput());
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
  for (const ExportFrame& frame : SceneInput().frames) {
    const Eigen::Matrix3d k_inv = frame.intrinsics.inverse();
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (!(frame.confidence(row, col) > frame.confidence_threshold))
          continue;
        occupied.insert(key(frame.world_from_cam *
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
  const ExportFrame& frame = SceneInput().frames[5];
  const fs::path stem = output / "mvs/stereo";
  const DenseMap depth = ReadColmapDenseMap(
      stem / "depth_maps" / (frame.image_name + ".geometric.bin"));
  const DenseMap normals = ReadColmapDenseMap(
      stem / "normal_maps" / (frame.image_name + ".geometric.bin"));
  ASSERT_EQ(depth.width, 518);
  ASSERT_EQ(depth.height, 392);
  ASSERT_EQ(normals.channels, 3);
  size_t with_depth = 0;
  for (int row = 0; row < 392; row += 7) {
    for (int col = 0; col < 518; col += 7) {
      const bool confident =
          frame.confidence(row, col) > frame.confidence_threshold;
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
  EXPECT_TRUE(fs::exists(output / "mvs/images" / frame.image_name));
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
  input.frames[7].world_from_cam.translation().x() =
      std::numeric_limits<double>::quiet_NaN();
  std::string error = ExportError(input, ExportOptions(), dir / "a");
  EXPECT_NE(error.find("frame 7 (rgb/1007.png)"), std::string::npos) << error;
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;

  input = SceneInput();
  input.frames[4].depth(10, 20) = std::numeric_limits<float>::infinity();
  error = ExportError(input, ExportOptions(), dir / "b");
  EXPECT_NE(error.find("frame 4 (rgb/1004.png)"), std::string::npos) << error;
  EXPECT_NE(error.find("(20, 10)"), std::string::npos) << error;
  EXPECT_FALSE(fs::exists(dir / "b" / "sparse")) << "nothing may be written";

  input = SceneInput();
  input.frames[2].world_from_cam.linear() *= 1.1;
  error = ExportError(input, ExportOptions(), dir / "c");
  EXPECT_NE(error.find("frame 2"), std::string::npos) << error;
  EXPECT_NE(error.find("rigid"), std::string::npos) << error;
}

TEST(Export, OtherBadInputsNameTheFrame) {
  const fs::path dir = testing::MakeTempDir("export_bad");
  ExportInput input = SceneInput();
  input.frames[1].image_name = "my image.png";
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "a").find("whitespace"),
            std::string::npos);
  input = SceneInput();
  input.frames[3].image_name = input.frames[2].image_name;
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "b").find("frame 3"),
            std::string::npos);
  input = SceneInput();
  input.frames[0].original_width = 700;
  EXPECT_NE(ExportError(input, ExportOptions(), dir / "c").find("518x"),
            std::string::npos);
  input = SceneInput();
  input.frames[6].rgb.clear();
  ExportOptions mvs;
  mvs.export_mvs = true;
  EXPECT_NE(ExportError(input, mvs, dir / "d").find("frame 6"),
            std::string::npos);
  input = SceneInput();
  input.frames[8].image_name = "rgb/1008.notanimage";
  EXPECT_NE(ExportError(input, mvs, dir / "f").find("frame 8"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "f" / "sparse")) << "refused before writing";
  EXPECT_NE(ExportError(ExportInput(), ExportOptions(), dir / "e")
                .find("no keyframes"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
