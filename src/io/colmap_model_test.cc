#include "vggt_slam/io/colmap_model.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

// A model that exercises every field: several camera models, an image
// without 2-D points, 2-D points without 3-D points, long tracks, and
// numbers that need all 17 significant digits.
ColmapModel RandomModel(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  ColmapModel model;
  const ColmapCameraModel kinds[] = {ColmapCameraModel::kPinhole,
                                     ColmapCameraModel::kSimpleRadial,
                                     ColmapCameraModel::kOpenCv};
  for (uint32_t id = 1; id <= 3; ++id) {
    ColmapCamera camera;
    camera.camera_id = id * 7;
    camera.model = kinds[id - 1];
    camera.width = 640 + id;
    camera.height = 480 + id;
    for (int k = 0; k < ColmapCameraModelNumParams(camera.model); ++k) {
      camera.params.push_back(500.0 / 3.0 + uniform(rng) * 1e-3 * k);
    }
    model.cameras.emplace(camera.camera_id, camera);
  }
  for (uint32_t id = 1; id <= 6; ++id) {
    ColmapImage image;
    image.image_id = id * 3;
    image.camera_id = 7 * (1 + id % 3);
    image.name = "sub/frame_" + std::to_string(id) + ".png";
    Eigen::Vector4d q(uniform(rng), uniform(rng), uniform(rng), uniform(rng));
    q.normalize();
    if (q[0] < 0) q = -q;
    image.cam_from_world_qwxyz = q;
    image.cam_from_world_translation =
        Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)) * 10.0;
    if (id != 4) {
      for (int k = 0; k < 20; ++k) {
        image.points2D.push_back({Eigen::Vector2d(320.0 + 300 * uniform(rng),
                                                  240 + 200 * uniform(rng)),
                                  kColmapInvalidPoint3DId});
      }
    }
    model.images.emplace(image.image_id, image);
  }
  // Points observed by 2-6 images, each through a free 2-D point.
  uint64_t next_id = 1000;
  std::vector<uint32_t> image_ids;
  for (const auto& [id, image] : model.images) {
    if (!image.points2D.empty()) image_ids.push_back(id);
  }
  for (int p = 0; p < 25; ++p) {
    ColmapPoint3D point;
    point.point3D_id = next_id += 1 + p % 3;
    point.xyz = Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)) * 1e3;
    point.rgb = {static_cast<uint8_t>(p * 9), 0, 255};
    point.error = std::abs(uniform(rng)) / 7.0;
    const size_t length = 2 + p % 4;
    for (size_t k = 0; k < length; ++k) {
      ColmapImage& image =
          model.images.at(image_ids[(p + k) % image_ids.size()]);
      for (uint32_t idx = 0; idx < image.points2D.size(); ++idx) {
        if (image.points2D[idx].point3D_id == kColmapInvalidPoint3DId) {
          image.points2D[idx].point3D_id = point.point3D_id;
          point.track.push_back({image.image_id, idx});
          break;
        }
      }
    }
    model.points3D.emplace(point.point3D_id, point);
  }
  return model;
}

void ExpectEqual(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, camera] : a.cameras) {
    const ColmapCamera& other = b.cameras.at(id);
    EXPECT_EQ(camera.model, other.model);
    EXPECT_EQ(camera.width, other.width);
    EXPECT_EQ(camera.height, other.height);
    EXPECT_EQ(camera.params, other.params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, image] : a.images) {
    const ColmapImage& other = b.images.at(id);
    EXPECT_EQ(image.name, other.name);
    EXPECT_EQ(image.camera_id, other.camera_id);
    EXPECT_EQ(image.cam_from_world_qwxyz, other.cam_from_world_qwxyz);
    EXPECT_EQ(image.cam_from_world_translation,
              other.cam_from_world_translation);
    ASSERT_EQ(image.points2D.size(), other.points2D.size());
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      EXPECT_EQ(image.points2D[k].xy, other.points2D[k].xy);
      EXPECT_EQ(image.points2D[k].point3D_id, other.points2D[k].point3D_id);
    }
  }
  ASSERT_EQ(a.points3D.size(), b.points3D.size());
  for (const auto& [id, point] : a.points3D) {
    const ColmapPoint3D& other = b.points3D.at(id);
    EXPECT_EQ(point.xyz, other.xyz);
    EXPECT_EQ(point.rgb, other.rgb);
    EXPECT_EQ(point.error, other.error);
    ASSERT_EQ(point.track.size(), other.track.size());
    for (size_t k = 0; k < point.track.size(); ++k) {
      EXPECT_EQ(point.track[k].image_id, other.track[k].image_id);
      EXPECT_EQ(point.track[k].point2D_idx, other.track[k].point2D_idx);
    }
  }
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in),
                     std::istreambuf_iterator<char>());
}

template <typename T>
T At(const std::string& bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

TEST(ColmapModel, BinaryRoundTripIsLossless) {
  const ColmapModel model = RandomModel(1);
  model.Validate();
  const fs::path dir = testing::MakeTempDir("colmap_bin");
  WriteColmapModel(dir, model, ColmapFormat::kBinary);
  ExpectEqual(model, ReadColmapModel(dir));
  ExpectEqual(model, ReadColmapModel(dir, ColmapFormat::kBinary));
}

TEST(ColmapModel, TextRoundTripIsLossless) {
  const ColmapModel model = RandomModel(2);
  const fs::path dir = testing::MakeTempDir("colmap_txt");
  WriteColmapModel(dir, model, ColmapFormat::kText);
  EXPECT_FALSE(fs::exists(dir / "cameras.bin"));
  ExpectEqual(model, ReadColmapModel(dir));
}

// Byte offsets from COLMAP's documented layout: cameras.bin is a uint64
// count, then per camera uint32 id, int32 model, uint64 width, uint64
// height, double params.
TEST(ColmapModel, CamerasBinaryLayout) {
  ColmapModel model;
  model.cameras[5] = {5, ColmapCameraModel::kPinhole, 640, 480, {1, 2, 3, 4}};
  const fs::path dir = testing::MakeTempDir("colmap_layout");
  WriteColmapModel(dir, model, ColmapFormat::kBinary);
  const std::string bytes = Slurp(dir / "cameras.bin");
  ASSERT_EQ(bytes.size(), 8u + 4 + 4 + 8 + 8 + 4 * 8);
  EXPECT_EQ(At<uint64_t>(bytes, 0), 1u);
  EXPECT_EQ(At<uint32_t>(bytes, 8), 5u);
  EXPECT_EQ(At<int32_t>(bytes, 12), 1);  // PINHOLE
  EXPECT_EQ(At<uint64_t>(bytes, 16), 640u);
  EXPECT_EQ(At<uint64_t>(bytes, 24), 480u);
  EXPECT_EQ(At<double>(bytes, 32), 1.0);
  EXPECT_EQ(At<double>(bytes, 56), 4.0);
  EXPECT_EQ(Slurp(dir / "points3D.bin"), std::string(8, '\0'));
  EXPECT_EQ(Slurp(dir / "images.bin"), std::string(8, '\0'));
}

// images.bin: uint32 id, 4 doubles qw qx qy qz, 3 doubles t, uint32 camera,
// NUL-terminated name, uint64 count, then (double x, double y, uint64 id);
// "no 3-D point" is uint64 max. points3D.bin: uint64 id, 3 doubles, 3 uint8,
// double error, uint64 length, (uint32 image, uint32 idx) pairs.
TEST(ColmapModel, ImagesAndPointsBinaryLayout) {
  ColmapModel model;
  model.cameras[1] = {1, ColmapCameraModel::kSimplePinhole, 10, 10, {5, 5, 5}};
  ColmapImage image;
  image.image_id = 2;
  image.camera_id = 1;
  image.name = "a.jpg";
  image.cam_from_world_qwxyz = {0, 1, 0, 0};
  image.cam_from_world_translation = {7, 8, 9};
  image.points2D = {{{1.5, 2.5}, 9}, {{3.5, 4.5}, kColmapInvalidPoint3DId}};
  model.images[2] = image;
  ColmapImage second = image;
  second.image_id = 3;
  second.name = "b.jpg";
  second.points2D = {{{0.5, 0.5}, 9}};
  model.images[3] = second;
  model.points3D[9] = {9, {1, 2, 3}, {10, 20, 30}, 0.25, {{2, 0}, {3, 0}}};
  const fs::path dir = testing::MakeTempDir("colmap_layout2");
  WriteColmapModel(dir, model, ColmapFormat::kBinary);

  const std::string images = Slurp(dir / "images.bin");
  const size_t record = 4 + 7 * 8 + 4 + 6 + 8;
  ASSERT_EQ(images.size(), 8 + record + 2 * 24 + record + 24);
  EXPECT_EQ(At<uint64_t>(images, 0), 2u);
  EXPECT_EQ(At<uint32_t>(images, 8), 2u);
  EXPECT_EQ(At<double>(images, 12), 0.0);   // qw first
  EXPECT_EQ(At<double>(images, 20), 1.0);   // qx
  EXPECT_EQ(At<double>(images, 44), 7.0);   // tx
  EXPECT_EQ(At<uint32_t>(images, 68), 1u);  // camera id
  EXPECT_EQ(images.substr(72, 6), std::string("a.jpg\0", 6));
  EXPECT_EQ(At<uint64_t>(images, 78), 2u);
  EXPECT_EQ(At<double>(images, 86), 1.5);
  EXPECT_EQ(At<uint64_t>(images, 102), 9u);
  EXPECT_EQ(At<uint64_t>(images, 126), 0xFFFFFFFFFFFFFFFFull);

  const std::string points = Slurp(dir / "points3D.bin");
  ASSERT_EQ(points.size(), 8u + 8 + 24 + 3 + 8 + 8 + 2 * 8);
  EXPECT_EQ(At<uint64_t>(points, 8), 9u);
  EXPECT_EQ(At<double>(points, 32), 3.0);
  EXPECT_EQ(At<uint8_t>(points, 41), 20);
  EXPECT_EQ(At<double>(points, 43), 0.25);
  EXPECT_EQ(At<uint64_t>(points, 51), 2u);
  EXPECT_EQ(At<uint32_t>(points, 59), 2u);
  EXPECT_EQ(At<uint32_t>(points, 67), 3u);
}

TEST(ColmapModel, TextLayoutHasMinusOneAndTheEmptySecondLine) {
  ColmapModel model;
  model.cameras[1] = {
      1, ColmapCameraModel::kPinhole, 640, 480, {500, 501, 320, 240}};
  ColmapImage image;
  image.image_id = 1;
  image.camera_id = 1;
  image.name = "x.png";
  image.points2D = {{{1.25, 2}, kColmapInvalidPoint3DId}};
  model.images[1] = image;
  image.image_id = 2;
  image.name = "y.png";
  image.points2D.clear();
  model.images[2] = image;
  const fs::path dir = testing::MakeTempDir("colmap_txt_layout");
  WriteColmapModel(dir, model, ColmapFormat::kText);
  const std::vector<std::string> lines = ReadLines(dir / "images.txt");
  ASSERT_EQ(lines.size(), 8u);
  EXPECT_EQ(lines[4], "1 1 0 0 0 0 0 0 1 x.png");
  EXPECT_EQ(lines[5], "1.25 2 -1");
  EXPECT_EQ(lines[6], "2 1 0 0 0 0 0 0 1 y.png");
  EXPECT_EQ(lines[7], "");
  EXPECT_EQ(ReadLines(dir / "cameras.txt").back(),
            "1 PINHOLE 640 480 500 501 320 240");
  ExpectEqual(model, ReadColmapModel(dir));
}

TEST(ColmapModel, RejectsNamesWithSpacesAndBrokenTracks) {
  ColmapModel model = RandomModel(3);
  const fs::path dir = testing::MakeTempDir("colmap_bad");
  ColmapModel spaced = model;
  spaced.images.begin()->second.name = "my photo.jpg";
  EXPECT_THROW(WriteColmapModel(dir, spaced, ColmapFormat::kText), InputError);
  EXPECT_FALSE(fs::exists(dir / "cameras.txt"));

  ColmapModel broken = model;
  broken.points3D.begin()->second.track.pop_back();
  try {
    broken.Validate();
    FAIL() << "a 2-D point naming a point whose track omits it must be refused";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("refer to it"), std::string::npos)
        << error.what();
  }
  ColmapModel missing_camera = model;
  missing_camera.images.begin()->second.camera_id = 12345;
  EXPECT_THROW(missing_camera.Validate(), InputError);
}

TEST(ColmapModel, TruncatedBinaryNamesTheFile) {
  const fs::path dir = testing::MakeTempDir("colmap_trunc");
  WriteColmapModel(dir, RandomModel(4), ColmapFormat::kBinary);
  const std::string bytes = Slurp(dir / "images.bin");
  WriteFileAtomically(
      dir / "images.bin",
      [&](std::ostream& out) { out << bytes.substr(0, bytes.size() - 5); },
      true);
  try {
    ReadColmapModel(dir);
    FAIL() << "truncated images.bin must be refused";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("images.bin"), std::string::npos)
        << error.what();
  }
}

TEST(ColmapModel, TextWithoutTheSecondImageLineNamesTheLine) {
  const fs::path dir = testing::MakeTempDir("colmap_noline");
  ColmapModel model;
  model.cameras[1] = {1, ColmapCameraModel::kPinhole, 4, 4, {1, 1, 2, 2}};
  WriteColmapModel(dir, model, ColmapFormat::kText);
  WriteFileAtomically(dir / "images.txt", [](std::ostream& out) {
    out << "# header\n1 1 0 0 0 0 0 0 1 a.png";
  });
  try {
    ReadColmapModel(dir);
    FAIL() << "an image without its POINTS2D line must be refused";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("images.txt:2"), std::string::npos)
        << error.what();
  }
}

TEST(ColmapModel, PoseConversionUsesCamFromWorld) {
  ColmapImage image;
  Rigid3d cam_from_world = Rigid3d::Identity();
  cam_from_world.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  cam_from_world.translation() = Eigen::Vector3d(1, -2, 3);
  image.SetCamFromWorld(cam_from_world);
  EXPECT_GE(image.cam_from_world_qwxyz[0], 0.0);
  EXPECT_NEAR(image.cam_from_world_qwxyz.norm(), 1.0, 1e-15);
  // A world point maps into the camera with R X + t.
  const Eigen::Vector3d world(0.5, 0.25, 4.0);
  EXPECT_LT((image.CamFromWorld() * world - cam_from_world * world).norm(),
            1e-12);
  EXPECT_EQ(image.cam_from_world_translation, Eigen::Vector3d(1, -2, 3));
}

}  // namespace
}  // namespace vggt_slam
