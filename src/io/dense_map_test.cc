#include "vggt_slam/io/dense_map.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cstring>
#include <fstream>
#include <iterator>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in),
                     std::istreambuf_iterator<char>());
}

// mvs/mat.h: "W&H&C&", then channel planes, each row-major.
TEST(DenseMap, FileLayoutIsPlanarRowMajor) {
  DenseMap map;
  map.width = 3;
  map.height = 2;
  map.channels = 2;
  map.values.resize(12);
  for (int c = 0; c < 2; ++c) {
    for (int row = 0; row < 2; ++row) {
      for (int col = 0; col < 3; ++col) {
        map.at(row, col, c) = 100.0f * c + 10.0f * row + col;
      }
    }
  }
  const fs::path path =
      testing::MakeTempDir("dense_map") / "a.jpg.geometric.bin";
  WriteColmapDenseMap(path, map);
  const std::string bytes = Slurp(path);
  ASSERT_EQ(bytes.size(), 6u + 12 * 4);
  EXPECT_EQ(bytes.substr(0, 6), "3&2&2&");
  const auto value = [&](size_t index) {
    float v;
    std::memcpy(&v, bytes.data() + 6 + 4 * index, 4);
    return v;
  };
  EXPECT_EQ(value(0), 0.0f);    // (row 0, col 0, channel 0)
  EXPECT_EQ(value(1), 1.0f);    // (row 0, col 1)
  EXPECT_EQ(value(3), 10.0f);   // (row 1, col 0)
  EXPECT_EQ(value(6), 100.0f);  // channel 1 starts after a full plane
  EXPECT_EQ(value(11), 112.0f);
  const DenseMap read = ReadColmapDenseMap(path);
  EXPECT_EQ(read.width, 3);
  EXPECT_EQ(read.height, 2);
  EXPECT_EQ(read.channels, 2);
  EXPECT_EQ(read.values, map.values);
}

TEST(DenseMap, MalformedFilesAreInputErrors) {
  const fs::path dir = testing::MakeTempDir("dense_bad");
  WriteFileAtomically(dir / "short.bin",
                      [](std::ostream& out) { out << "4&4&1&abc"; });
  EXPECT_THROW(ReadColmapDenseMap(dir / "short.bin"), InputError);
  WriteFileAtomically(dir / "text.bin",
                      [](std::ostream& out) { out << "hello"; });
  EXPECT_THROW(ReadColmapDenseMap(dir / "text.bin"), InputError);
}

// Depth of the plane n . X = d seen by a camera at the origin.
ImageF PlaneDepth(const Eigen::Matrix3d& k,
                  const Eigen::Vector3d& normal,
                  double offset,
                  int width,
                  int height) {
  ImageF depth(height, width);
  const Eigen::Matrix3d k_inv = k.inverse();
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector3d ray = k_inv * Eigen::Vector3d(col, row, 1);
      depth(row, col) = static_cast<float>(offset / normal.dot(ray));
    }
  }
  return depth;
}

TEST(DenseMap, NormalsOfATiltedPlaneFaceTheCamera) {
  Eigen::Matrix3d k;
  k << 300, 0, 40, 0, 300, 30, 0, 0, 1;
  const Eigen::Vector3d normal = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  const ImageF depth = PlaneDepth(k, normal, 2.0, 80, 60);
  for (const int radius : {0, 3}) {
    NormalEstimationOptions options;
    options.smoothing_radius_px = radius;
    const DenseMap normals = NormalMapFromDepth(depth, k, options);
    ASSERT_EQ(normals.channels, 3);
    for (const auto& [row, col] : {std::pair{0, 0}, {30, 40}, {59, 79}}) {
      const Eigen::Vector3d estimated(normals.at(row, col, 0),
                                      normals.at(row, col, 1),
                                      normals.at(row, col, 2));
      // The plane's normal pointing at the camera is -normal (d > 0).
      EXPECT_LT((estimated + normal).norm(), 1e-4)
          << "radius " << radius << " pixel " << row << "," << col;
    }
  }
}

TEST(DenseMap, NoNormalWithoutDepthOrAcrossAnEdge) {
  Eigen::Matrix3d k;
  k << 100, 0, 10, 0, 100, 10, 0, 0, 1;
  ImageF depth = ImageF::Constant(20, 20, 2.0f);
  depth(5, 5) = 0.0f;
  // A column of isolated foreground pixels: every neighbour is an edge.
  for (int row = 0; row < 20; ++row) depth(row, 15) = 1.0f;
  NormalEstimationOptions options;
  options.smoothing_radius_px = 0;
  const DenseMap normals = NormalMapFromDepth(depth, k, options);
  EXPECT_EQ(normals.at(5, 5, 2), 0.0f);
  EXPECT_EQ(normals.at(10, 15, 0), 0.0f);
  EXPECT_EQ(normals.at(10, 15, 2), 0.0f);
  EXPECT_NEAR(normals.at(10, 5, 2), -1.0f, 1e-6);
}

}  // namespace
}  // namespace vggt_slam
