// The exports opened by the real tools: Debian's COLMAP 3.8 binary and
// Open3D. The reconstruction is built from real data with known geometry:
// 7-Scenes "redkitchen" frames with their ground-truth poses and depth
// (../shared/data/sevenscenes_redkitchen), turned into what the network
// would predict: a 518 x 392 grid with VGGT's intrinsics and depth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <set>
#include <unordered_map>

#include "vggt_slam/io/colmap_model.h"
#include "vggt_slam/io/export.h"
#include "vggt_slam/io/ply.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

constexpr int kOriginalWidth = 640;
constexpr int kOriginalHeight = 480;
constexpr int kGridWidth = 518;
constexpr int kGridHeight = 392;  // 480 * 518 / 640 = 388.5 -> 392
// camera-intrinsics.txt of the data set (pixel centres at integers).
constexpr double kFocal = 585.0;
constexpr double kCx = 320.0;
constexpr double kCy = 240.0;

fs::path DataDir() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

std::string FrameName(int index, const char* kind) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.%s", index, kind);
  return name;
}

testing::CommandResult Colmap(const std::string& arguments) {
  const testing::CommandResult result =
      testing::RunCommand("QT_QPA_PLATFORM=offscreen colmap " + arguments);
  EXPECT_EQ(result.exit_code, 0) << "colmap " << arguments << "\n"
                                 << result.out << result.err;
  return result;
}

Rigid3d Orthonormalised(const Eigen::Matrix4d& matrix) {
  // The published poses are orthonormal to about 2e-4 only.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      matrix.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Rigid3d pose = Rigid3d::Identity();
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  pose.translation() = matrix.topRightCorner<3, 1>();
  return pose;
}

Rigid3d GroundTruthPose(int index) {
  const Trajectory poses =
      ReadSevenScenesPoses(DataDir() / FrameName(index, "pose.txt"));
  return Orthonormalised(poses.world_from_cam.at(0).matrix());
}

// Depth in metres at the original resolution; 0 where invalid.
cv::Mat GroundTruthDepth(int index) {
  const cv::Mat raw =
      cv::imread((DataDir() / FrameName(index, "depth.png")).string(),
                 cv::IMREAD_ANYDEPTH);
  EXPECT_EQ(raw.type(), CV_16U);
  cv::Mat depth(raw.size(), CV_32F);
  for (int row = 0; row < raw.rows; ++row) {
    for (int col = 0; col < raw.cols; ++col) {
      const uint16_t mm = raw.at<uint16_t>(row, col);
      depth.at<float>(row, col) = (mm == 0 || mm == 65535) ? 0.0f : mm * 1e-3f;
    }
  }
  return depth;
}

// What the network would predict for 7-Scenes frame `index`: the image
// resized to the grid (crop mode does not crop a 4:3 image), intrinsics and
// depth in grid pixels with VGGT's convention (pixel centres at integers).
ExportCamera SevenScenesCamera(int index) {
  const double sx = static_cast<double>(kGridWidth) / kOriginalWidth;
  const double sy = static_cast<double>(kGridHeight) / kOriginalHeight;
  ExportCamera camera;
  camera.image_name = FrameName(index, "color.jpg");
  camera.timestamp_s = index;
  camera.original_width = kOriginalWidth;
  camera.original_height = kOriginalHeight;
  camera.world_from_cam = GroundTruthPose(index);
  // u_grid + 0.5 = sx * (u_original + 0.5): the resize maps pixel corners.
  camera.intrinsics << kFocal * sx, 0, sx * (kCx + 0.5) - 0.5, 0, kFocal * sy,
      sy * (kCy + 0.5) - 0.5, 0, 0, 1;
  camera.confidence_threshold = 1.0f;
  return camera;
}

ExportMaps SevenScenesMaps(int index) {
  const double sx = static_cast<double>(kGridWidth) / kOriginalWidth;
  const double sy = static_cast<double>(kGridHeight) / kOriginalHeight;
  ExportMaps frame;
  const cv::Mat depth = GroundTruthDepth(index);
  frame.depth = ImageF::Zero(kGridHeight, kGridWidth);
  // Bilinear resampling where all four samples are valid and lie on one
  // surface (within 2 %); 0 elsewhere.
  for (int row = 0; row < kGridHeight; ++row) {
    for (int col = 0; col < kGridWidth; ++col) {
      const double x = (col + 0.5) / sx - 0.5;
      const double y = (row + 0.5) / sy - 0.5;
      const int x0 = static_cast<int>(std::floor(x));
      const int y0 = static_cast<int>(std::floor(y));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= kOriginalWidth ||
          y0 + 1 >= kOriginalHeight) {
        continue;
      }
      const float d00 = depth.at<float>(y0, x0);
      const float d01 = depth.at<float>(y0, x0 + 1);
      const float d10 = depth.at<float>(y0 + 1, x0);
      const float d11 = depth.at<float>(y0 + 1, x0 + 1);
      const float low = std::min({d00, d01, d10, d11});
      const float high = std::max({d00, d01, d10, d11});
      if (!(low > 0) || high > 1.02f * low) continue;
      const double fx = x - x0;
      const double fy = y - y0;
      frame.depth(row, col) =
          static_cast<float>((1 - fy) * ((1 - fx) * d00 + fx * d01) +
                             fy * ((1 - fx) * d10 + fx * d11));
    }
  }
  frame.confidence = (frame.depth.array() > 0).cast<float>() * 2.0f;
  const cv::Mat bgr =
      cv::imread((DataDir() / FrameName(index, "color.jpg")).string());
  cv::Mat resized;
  cv::resize(
      bgr, resized, cv::Size(kGridWidth, kGridHeight), 0, 0, cv::INTER_AREA);
  frame.rgb.resize(static_cast<size_t>(kGridWidth) * kGridHeight * 3);
  for (int row = 0; row < kGridHeight; ++row) {
    for (int col = 0; col < kGridWidth; ++col) {
      const cv::Vec3b pixel = resized.at<cv::Vec3b>(row, col);
      for (int c = 0; c < 3; ++c) {
        frame.rgb[(static_cast<size_t>(row) * kGridWidth + col) * 3 + c] =
            pixel[2 - c];
      }
    }
  }
  return frame;
}

// Keyframes 0, 8, ..., 232 of the sequence.
constexpr int kFirstFrame = 0;
constexpr int kFrameStep = 8;
constexpr int kNumFrames = 30;

int SevenScenesIndex(size_t keyframe) {
  return kFirstFrame + kFrameStep * static_cast<int>(keyframe);
}

// The maps are made when the export asks for them, as a long run reads them.
ExportInput SevenScenesInput(int num_frames = kNumFrames) {
  ExportInput input;
  for (int i = 0; i < num_frames; ++i) {
    input.cameras.push_back(SevenScenesCamera(SevenScenesIndex(i)));
  }
  input.load_maps = [](size_t i) {
    return SevenScenesMaps(SevenScenesIndex(i));
  };
  return input;
}

std::map<std::string, double> ParseAnalyzer(const std::string& text) {
  // Lines such as "Mean track length: 3.912" (prefixed by glog on stderr
  // in some builds).
  std::map<std::string, double> values;
  const std::regex line(R"(([A-Z][A-Za-z ]+):\s*([0-9.eE+-]+))");
  for (std::sregex_iterator it(text.begin(), text.end(), line), end; it != end;
       ++it) {
    values[(*it)[1]] = std::stod((*it)[2]);
  }
  return values;
}

class SevenScenesExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    input_ = new ExportInput(SevenScenesInput());
    output_ = new fs::path(testing::MakeTempDir("interop") / "out");
    ExportOptions options;
    options.export_mvs = true;
    summary_ = new ExportSummary(Export(*input_, options, *output_));
  }
  static void TearDownTestSuite() {
    std::error_code error;
    fs::remove_all(output_->parent_path(), error);
    delete input_;
    delete output_;
    delete summary_;
  }

  static ExportInput* input_;
  static fs::path* output_;
  static ExportSummary* summary_;
};
ExportInput* SevenScenesExport::input_ = nullptr;
fs::path* SevenScenesExport::output_ = nullptr;
ExportSummary* SevenScenesExport::summary_ = nullptr;

TEST_F(SevenScenesExport, CamerasAreTheDataSetsIntrinsics) {
  const ColmapModel model = ReadColmapModel(*output_ / "sparse/0");
  ASSERT_EQ(model.cameras.size(), static_cast<size_t>(kNumFrames));
  // Undoing the resize must give back the published camera, in COLMAP's
  // convention (upper-left pixel centre at 0.5).
  for (const auto& [id, camera] : model.cameras) {
    EXPECT_EQ(camera.width, 640u);
    EXPECT_EQ(camera.height, 480u);
    EXPECT_NEAR(camera.params[0], kFocal, 1e-9);
    EXPECT_NEAR(camera.params[1], kFocal, 1e-9);
    EXPECT_NEAR(camera.params[2], kCx + 0.5, 1e-9);
    EXPECT_NEAR(camera.params[3], kCy + 0.5, 1e-9);
  }
}

// Acceptance 1: our .bin through COLMAP's converter reads back like our own
// .txt writer.
TEST_F(SevenScenesExport, ModelConverterAgreesWithOurTextWriter) {
  const fs::path dir = output_->parent_path();
  const fs::path converted = dir / "converted";
  const fs::path ours = dir / "ours_txt";
  fs::create_directories(converted);
  fs::create_directories(ours);
  Colmap("model_converter --input_path " + (*output_ / "sparse/0").string() +
         " --output_path " + converted.string() + " --output_type TXT");
  const ColmapModel binary = ReadColmapModel(*output_ / "sparse/0");
  WriteColmapModel(ours, binary, ColmapFormat::kText);
  const ColmapModel from_colmap =
      ReadColmapModel(converted, ColmapFormat::kText);
  const ColmapModel from_ours = ReadColmapModel(ours, ColmapFormat::kText);

  ASSERT_EQ(from_colmap.cameras.size(), from_ours.cameras.size());
  for (const auto& [id, camera] : from_ours.cameras) {
    const ColmapCamera& other = from_colmap.cameras.at(id);
    EXPECT_EQ(other.model, camera.model);
    EXPECT_EQ(other.width, camera.width);
    EXPECT_EQ(other.height, camera.height);
    EXPECT_EQ(other.params, camera.params);
  }
  ASSERT_EQ(from_colmap.images.size(), from_ours.images.size());
  for (const auto& [id, image] : from_ours.images) {
    const ColmapImage& other = from_colmap.images.at(id);
    EXPECT_EQ(other.name, image.name);
    EXPECT_EQ(other.camera_id, image.camera_id);
    EXPECT_LT((other.cam_from_world_qwxyz - image.cam_from_world_qwxyz)
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
    EXPECT_LT(
        (other.cam_from_world_translation - image.cam_from_world_translation)
            .cwiseAbs()
            .maxCoeff(),
        1e-12);
    ASSERT_EQ(other.points2D.size(), image.points2D.size());
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      EXPECT_EQ(other.points2D[k].xy, image.points2D[k].xy);
      EXPECT_EQ(other.points2D[k].point3D_id, image.points2D[k].point3D_id);
    }
  }
  ASSERT_EQ(from_colmap.points3D.size(), from_ours.points3D.size());
  for (const auto& [id, point] : from_ours.points3D) {
    const ColmapPoint3D& other = from_colmap.points3D.at(id);
    EXPECT_EQ(other.xyz, point.xyz);
    EXPECT_EQ(other.rgb, point.rgb);
    EXPECT_NEAR(other.error, point.error, 1e-12);
    std::set<std::pair<uint32_t, uint32_t>> track;
    std::set<std::pair<uint32_t, uint32_t>> other_track;
    for (const ColmapTrackElement& e : point.track) {
      track.emplace(e.image_id, e.point2D_idx);
    }
    for (const ColmapTrackElement& e : other.track) {
      other_track.emplace(e.image_id, e.point2D_idx);
    }
    EXPECT_EQ(other_track, track);
  }
}

// Acceptance 2: COLMAP counts exactly what we wrote.
TEST_F(SevenScenesExport, ModelAnalyzerCountsWhatWeWrote) {
  const testing::CommandResult result =
      Colmap("model_analyzer --path " + (*output_ / "sparse/0").string());
  const std::map<std::string, double> values =
      ParseAnalyzer(result.out + result.err);
  ASSERT_TRUE(values.count("Mean track length")) << result.out << result.err;
  EXPECT_EQ(values.at("Cameras"), static_cast<double>(summary_->num_cameras));
  EXPECT_EQ(values.at("Images"), static_cast<double>(summary_->num_images));
  EXPECT_EQ(values.at("Registered images"),
            static_cast<double>(summary_->num_images));
  EXPECT_EQ(values.at("Points"), static_cast<double>(summary_->num_points3D));
  EXPECT_EQ(values.at("Observations"),
            static_cast<double>(summary_->num_observations));
  EXPECT_NEAR(
      values.at("Mean track length"), summary_->mean_track_length, 1e-5);
  EXPECT_GE(values.at("Mean track length"), 2.0);
  std::cout << "model_analyzer on the export:\n" << result.out << result.err;
}

// Acceptance 3, sparse: COLMAP re-triangulates every track from our 2-D
// observations, cameras and poses alone and measures the reprojection error.
TEST_F(SevenScenesExport, PointTriangulatorAcceptsTheModel) {
  const fs::path dir = output_->parent_path() / "triangulate";
  const fs::path features = dir / "features";
  const fs::path triangulated = dir / "model";
  fs::create_directories(features);
  fs::create_directories(triangulated);
  const ColmapModel model = ReadColmapModel(*output_ / "sparse/0");

  // Our 2-D points become the database's keypoints (same order, so
  // point2D indices match) and our tracks its matches.
  std::string list;
  for (const auto& [id, image] : model.images) {
    list += image.name + "\n";
    WriteFileAtomically(features / (image.name + ".txt"),
                        [&](std::ostream& out) {
                          out << image.points2D.size() << " 128\n";
                          const std::string zeros = [] {
                            std::string text;
                            for (int k = 0; k < 128; ++k) text += " 0";
                            return text;
                          }();
                          for (const ColmapPoint2D& point : image.points2D) {
                            out.precision(17);
                            out << point.xy.x() << ' ' << point.xy.y() << " 1 0"
                                << zeros << '\n';
                          }
                        });
  }
  WriteFileAtomically(dir / "images.txt",
                      [&](std::ostream& out) { out << list; });
  std::map<std::pair<uint32_t, uint32_t>,
           std::vector<std::pair<uint32_t, uint32_t>>>
      matches;
  for (const auto& [id, point] : model.points3D) {
    for (size_t a = 0; a < point.track.size(); ++a) {
      for (size_t b = a + 1; b < point.track.size(); ++b) {
        ColmapTrackElement first = point.track[a];
        ColmapTrackElement second = point.track[b];
        if (first.image_id > second.image_id) std::swap(first, second);
        matches[{first.image_id, second.image_id}].emplace_back(
            first.point2D_idx, second.point2D_idx);
      }
    }
  }
  WriteFileAtomically(dir / "matches.txt", [&](std::ostream& out) {
    for (const auto& [pair, indices] : matches) {
      out << model.images.at(pair.first).name << ' '
          << model.images.at(pair.second).name << '\n';
      for (const auto& [i, j] : indices) out << i << ' ' << j << '\n';
      out << '\n';
    }
  });
  const std::string database = (dir / "database.db").string();
  Colmap("feature_importer --database_path " + database + " --image_path " +
         DataDir().string() + " --import_path " + features.string() +
         " --image_list_path " + (dir / "images.txt").string() +
         " --ImageReader.camera_model PINHOLE --ImageReader.single_camera 1");
  Colmap("matches_importer --database_path " + database +
         " --match_list_path " + (dir / "matches.txt").string() +
         " --match_type raw --SiftMatching.use_gpu 0");
  Colmap("point_triangulator --database_path " + database + " --image_path " +
         DataDir().string() + " --input_path " +
         (*output_ / "sparse/0").string() + " --output_path " +
         triangulated.string() + " --clear_points 1");
  const testing::CommandResult analysis =
      Colmap("model_analyzer --path " + triangulated.string());
  const std::map<std::string, double> values =
      ParseAnalyzer(analysis.out + analysis.err);
  ASSERT_TRUE(values.count("Mean reprojection error"))
      << analysis.out << analysis.err;
  std::cout << "model_analyzer after point_triangulator:\n"
            << analysis.out << analysis.err;
  EXPECT_EQ(values.at("Registered images"), static_cast<double>(kNumFrames));
  EXPECT_GT(values.at("Points"), 0.5 * summary_->num_points3D);
  EXPECT_LT(values.at("Mean reprojection error"), 1.0);
}

// Hash grid of ground-truth surface samples for nearest-distance queries.
class SurfaceSamples {
 public:
  explicit SurfaceSamples(double cell) : cell_(cell) {}
  void Add(const Eigen::Vector3d& x) {
    cells_[Key(x)].push_back(x.cast<float>());
  }
  // Distance to the nearest sample, capped at the cell size.
  double Distance(const Eigen::Vector3d& x) const {
    double best = cell_;
    const std::array<long, 3> key = Cell(x);
    for (long dx = -1; dx <= 1; ++dx) {
      for (long dy = -1; dy <= 1; ++dy) {
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it =
              cells_.find(Pack({key[0] + dx, key[1] + dy, key[2] + dz}));
          if (it == cells_.end()) continue;
          for (const Eigen::Vector3f& sample : it->second) {
            best = std::min(best, (sample.cast<double>() - x).norm());
          }
        }
      }
    }
    return best;
  }

 private:
  std::array<long, 3> Cell(const Eigen::Vector3d& x) const {
    return {std::lround(std::floor(x.x() / cell_)),
            std::lround(std::floor(x.y() / cell_)),
            std::lround(std::floor(x.z() / cell_))};
  }
  static uint64_t Pack(const std::array<long, 3>& c) {
    return (static_cast<uint64_t>(c[0] + (1 << 20)) << 42) |
           (static_cast<uint64_t>(c[1] + (1 << 20)) << 21) |
           static_cast<uint64_t>(c[2] + (1 << 20));
  }
  uint64_t Key(const Eigen::Vector3d& x) const { return Pack(Cell(x)); }

  double cell_;
  std::unordered_map<uint64_t, std::vector<Eigen::Vector3f>> cells_;
};

// Acceptance 3, dense: stereo_fusion on the exported workspace, unchanged
// defaults, then both meshers.
TEST_F(SevenScenesExport, StereoFusionReproducesTheSurface) {
  const fs::path mvs = *output_ / "mvs";
  const fs::path fused = mvs / "fused.ply";
  Colmap("stereo_fusion --workspace_path " + mvs.string() +
         " --workspace_format COLMAP --input_type geometric --output_path " +
         fused.string());
  const PlyVertices vertices = ReadPlyVertices(fused);

  // Accuracy: distance of every fused point to the ground-truth surface
  // (every valid depth pixel of the keyframes at the original resolution).
  // Completeness: the expected points are that surface sampled once per
  // 1 cm voxel; the fraction of them with a fused point within 2 cm, as in
  // the usual MVS benchmarks.
  SurfaceSamples surface(0.02);
  std::unordered_map<uint64_t, Eigen::Vector3d> expected_points;
  const auto voxel_key = [](const Eigen::Vector3d& x) {
    uint64_t key = 0;
    for (int axis = 0; axis < 3; ++axis) {
      key = (key << 21) |
            static_cast<uint64_t>(std::lround(std::floor(x[axis] / 0.01)) +
                                  (1 << 20));
    }
    return key;
  };
  for (int i = 0; i < kNumFrames; ++i) {
    const int index = kFirstFrame + kFrameStep * i;
    const cv::Mat depth = GroundTruthDepth(index);
    const Rigid3d world_from_cam = GroundTruthPose(index);
    for (int row = 0; row < depth.rows; ++row) {
      for (int col = 0; col < depth.cols; ++col) {
        const float d = depth.at<float>(row, col);
        if (!(d > 0)) continue;
        const Eigen::Vector3d x =
            world_from_cam * Eigen::Vector3d(d * (col - kCx) / kFocal,
                                             d * (row - kCy) / kFocal,
                                             d);
        surface.Add(x);
        expected_points.emplace(voxel_key(x), x);
      }
    }
  }
  SurfaceSamples fused_samples(0.02);
  size_t within = 0;
  std::vector<double> distances;
  distances.reserve(vertices.count);
  for (size_t v = 0; v < vertices.count; ++v) {
    const Eigen::Vector3d x(vertices.Column("x")[v],
                            vertices.Column("y")[v],
                            vertices.Column("z")[v]);
    fused_samples.Add(x);
    const double distance = surface.Distance(x);
    within += distance < 0.02;
    distances.push_back(distance);
  }
  std::nth_element(distances.begin(),
                   distances.begin() + distances.size() / 2,
                   distances.end());
  size_t covered = 0;
  for (const auto& [key, x] : expected_points) {
    covered += fused_samples.Distance(x) < 0.02;
  }
  const double accuracy = static_cast<double>(within) / vertices.count;
  const double completeness =
      static_cast<double>(covered) / expected_points.size();
  std::cout << "stereo_fusion: " << vertices.count << " fused points; "
            << 100.0 * accuracy
            << " % within 2 cm of the ground-truth surface (median "
            << 1000.0 * distances[distances.size() / 2] << " mm); "
            << 100.0 * completeness << " % of " << expected_points.size()
            << " expected surface points have a fused point within 2 cm\n";
  ASSERT_TRUE(vertices.Has("nx"));
  EXPECT_GE(completeness, 0.5);
  EXPECT_GE(accuracy, 0.5);

  // Poisson meshing runs on the fused points unchanged. Octree depth 9
  // instead of 13 and one thread only keep the test short on a loaded
  // machine; the trimming threshold is a density, which scales with the
  // depth, so it moves from 10 (of 13) to 7 (of 9) with it. Debian's COLMAP
  // 3.8 is built without CGAL, so delaunay_mesher cannot run with it at all.
  Colmap("poisson_mesher --input_path " + fused.string() + " --output_path " +
         (mvs / "meshed-poisson.ply").string() +
         " --PoissonMeshing.depth 9 --PoissonMeshing.trim 7"
         " --PoissonMeshing.num_threads 1");
  const PlyVertices mesh = ReadPlyVertices(mvs / "meshed-poisson.ply");
  EXPECT_GT(mesh.count, 1000u);
}

// Acceptance 4: Open3D reads the dense PLY with our count, coordinates and
// colours (each confident pixel back-projected, in frame and pixel order).
TEST(DensePlyInterop, Open3dReadsOurPointsAndColours) {
  const ExportInput input = SevenScenesInput(3);
  const fs::path dir = testing::MakeTempDir("open3d");
  Export(input, ExportOptions(), dir / "out");
  std::vector<Eigen::Vector3d> expected_xyz;
  std::vector<std::array<uint8_t, 3>> expected_rgb;
  for (size_t i = 0; i < input.cameras.size(); ++i) {
    const ExportCamera& camera = input.cameras[i];
    const ExportMaps frame = input.load_maps(i);
    const Eigen::Matrix3d k_inv = camera.intrinsics.inverse();
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (!(frame.confidence(row, col) > camera.confidence_threshold))
          continue;
        expected_xyz.push_back(camera.world_from_cam *
                               (static_cast<double>(frame.depth(row, col)) *
                                (k_inv * Eigen::Vector3d(col, row, 1))));
        const size_t index =
            (static_cast<size_t>(row) * frame.width() + col) * 3;
        expected_rgb.push_back(
            {frame.rgb[index], frame.rgb[index + 1], frame.rgb[index + 2]});
      }
    }
  }
  const fs::path dump = dir / "open3d.bin";
  const testing::CommandResult result = testing::RunCommand(
      "/usr/bin/python3 " +
      (testing::SourceDir() / "tests/scripts/read_ply_open3d.py").string() +
      " " + (dir / "out/dense/points.ply").string() + " " + dump.string());
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  std::ifstream in(dump, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)),
                          std::istreambuf_iterator<char>());
  uint64_t count = 0;
  ASSERT_GE(bytes.size(), 8u);
  std::memcpy(&count, bytes.data(), 8);
  ASSERT_EQ(count, expected_xyz.size());
  ASSERT_EQ(bytes.size(), 8 + count * 27);
  double max_error = 0.0;
  size_t colour_mismatches = 0;
  for (size_t i = 0; i < count; ++i) {
    Eigen::Vector3d xyz;
    std::memcpy(xyz.data(), bytes.data() + 8 + 24 * i, 24);
    max_error = std::max(max_error, (xyz - expected_xyz[i]).norm());
    for (int c = 0; c < 3; ++c) {
      colour_mismatches +=
          static_cast<uint8_t>(bytes[8 + 24 * count + 3 * i + c]) !=
          expected_rgb[i][c];
    }
  }
  // Float32 storage: about 1e-7 relative at a few metres.
  EXPECT_LT(max_error, 1e-6);
  EXPECT_EQ(colour_mismatches, 0u);
}

}  // namespace
}  // namespace vggt_slam
