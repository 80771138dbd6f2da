// PLY point clouds: the dense output (binary little-endian; float x y z,
// uchar red green blue, float confidence) and a reader for the vertex
// element of binary little-endian or ASCII PLY files with scalar properties,
// which also reads COLMAP's fused.ply.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

struct ColoredPoint {
  Eigen::Vector3f xyz = Eigen::Vector3f::Zero();
  std::array<uint8_t, 3> rgb{0, 0, 0};
  float confidence = 0.0f;
};

// The header of a dense point cloud with `num_points` vertices.
std::string PointCloudPlyHeader(size_t num_points);
// Appends one 19-byte vertex record (x y z red green blue confidence).
void AppendPointCloudPlyRecord(const ColoredPoint& point, std::string* buffer);

// Writes `points` through WriteFileAtomically.
void WritePointCloudPly(const std::filesystem::path& path,
                        const std::vector<ColoredPoint>& points);

// The vertex element of a PLY file, every scalar property as double.
struct PlyVertices {
  size_t count = 0;
  std::vector<std::string> names;            // property names in file order
  std::vector<std::vector<double>> columns;  // columns[property][vertex]

  // The column of property `name`; throws InputError if absent.
  const std::vector<double>& Column(const std::string& name) const;
  bool Has(const std::string& name) const;
};

// Reads the vertex element (other elements, e.g. faces, must come after it
// and are skipped). Throws InputError naming the file for list properties in
// the vertex element, big-endian files, or truncated data.
PlyVertices ReadPlyVertices(const std::filesystem::path& path);

}  // namespace vggt_slam
