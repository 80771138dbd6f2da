#include "vggt_slam/io/ply.h"

#include <gtest/gtest.h>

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

TEST(Ply, WritesBinaryLittleEndianRecordsOf19Bytes) {
  const std::vector<ColoredPoint> points = {
      {Eigen::Vector3f(1.5f, -2.0f, 3.25f), {255, 0, 7}, 2.5f},
      {Eigen::Vector3f(0.0f, 1e-3f, -1e6f), {1, 2, 3}, 1.0f}};
  const fs::path path = testing::MakeTempDir("ply") / "points.ply";
  WritePointCloudPly(path, points);
  const std::string bytes = Slurp(path);
  const std::string header = PointCloudPlyHeader(2);
  ASSERT_EQ(bytes.size(), header.size() + 2 * 19);
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  EXPECT_NE(header.find("format binary_little_endian 1.0\n"),
            std::string::npos);
  EXPECT_NE(header.find("element vertex 2\n"), std::string::npos);
  // First record: x = 1.5f = 0x3FC00000 little-endian, then the colour.
  const std::string first = bytes.substr(header.size(), 19);
  EXPECT_EQ(first.substr(0, 4), std::string("\x00\x00\xc0\x3f", 4));
  EXPECT_EQ(static_cast<unsigned char>(first[12]), 255);
  EXPECT_EQ(static_cast<unsigned char>(first[14]), 7);
}

TEST(Ply, ReadsBackWhatItWrote) {
  std::vector<ColoredPoint> points;
  for (int i = 0; i < 100; ++i) {
    points.push_back({Eigen::Vector3f(i * 0.1f, -i * 1.0f, i * i * 0.01f),
                      {static_cast<uint8_t>(i), static_cast<uint8_t>(2 * i), 9},
                      1.0f + i});
  }
  const fs::path path = testing::MakeTempDir("ply_rt") / "points.ply";
  WritePointCloudPly(path, points);
  const PlyVertices vertices = ReadPlyVertices(path);
  ASSERT_EQ(vertices.count, 100u);
  EXPECT_EQ(vertices.names,
            (std::vector<std::string>{
                "x", "y", "z", "red", "green", "blue", "confidence"}));
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(vertices.Column("x")[i], points[i].xyz.x());
    EXPECT_EQ(vertices.Column("z")[i], points[i].xyz.z());
    EXPECT_EQ(vertices.Column("green")[i], points[i].rgb[1]);
    EXPECT_EQ(vertices.Column("confidence")[i], points[i].confidence);
  }
  EXPECT_THROW(vertices.Column("nx"), InputError);
}

TEST(Ply, ReadsAsciiAndSkipsLaterElements) {
  const fs::path path = testing::MakeTempDir("ply_ascii") / "mesh.ply";
  WriteFileAtomically(path, [](std::ostream& out) {
    out << "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
           "property uchar red\nelement face 1\nproperty list uchar int "
           "vertex_indices\nend_header\n0.5 10\n-2 255\n3 0 1 1\n";
  });
  const PlyVertices vertices = ReadPlyVertices(path);
  ASSERT_EQ(vertices.count, 2u);
  EXPECT_EQ(vertices.Column("x")[1], -2.0);
  EXPECT_EQ(vertices.Column("red")[1], 255.0);
}

TEST(Ply, TruncatedBinaryIsAnInputError) {
  const fs::path path = testing::MakeTempDir("ply_trunc") / "points.ply";
  WriteFileAtomically(
      path,
      [](std::ostream& out) { out << PointCloudPlyHeader(3) << "short"; },
      true);
  EXPECT_THROW(ReadPlyVertices(path), InputError);
}

}  // namespace
}  // namespace vggt_slam
