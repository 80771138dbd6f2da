#include "vggt_slam/io/dense_map.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <ostream>
#include <sstream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace fs = std::filesystem;

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the dense-map codec assumes a little-endian host");

DenseMap DenseMapFromImage(const ImageF& image) {
  DenseMap map;
  map.width = static_cast<int>(image.cols());
  map.height = static_cast<int>(image.rows());
  map.channels = 1;
  map.values.assign(image.data(), image.data() + image.size());
  return map;
}

void WriteColmapDenseMap(const fs::path& path, const DenseMap& map) {
  VGGT_SLAM_CHECK(map.values.size() == static_cast<size_t>(map.width) *
                                           map.height * map.channels,
                  "dense map size mismatch for " << path.string());
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out << map.width << '&' << map.height << '&' << map.channels << '&';
        out.write(
            reinterpret_cast<const char*>(map.values.data()),
            static_cast<std::streamsize>(map.values.size() * sizeof(float)));
      },
      true);
}

DenseMap ReadColmapDenseMap(const fs::path& path) {
  RequireFile(path, "dense map");
  std::ifstream in(path, std::ios::binary);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  const std::string data((std::istreambuf_iterator<char>(in)),
                         std::istreambuf_iterator<char>());
  DenseMap map;
  // Header: three decimal integers, each followed by '&'.
  size_t offset = 0;
  long long dims[3] = {0, 0, 0};
  for (long long& dim : dims) {
    const size_t amp = data.find('&', offset);
    if (amp == std::string::npos || amp == offset || amp - offset > 10) {
      VGGT_SLAM_THROW_INPUT(path.string()
                            << ": not a COLMAP dense map (expected a "
                               "\"WIDTH&HEIGHT&CHANNELS&\" header)");
    }
    for (size_t i = offset; i < amp; ++i) {
      if (data[i] < '0' || data[i] > '9') {
        VGGT_SLAM_THROW_INPUT(path.string() << ": malformed dense-map header");
      }
      dim = dim * 10 + (data[i] - '0');
    }
    offset = amp + 1;
  }
  if (dims[0] <= 0 || dims[1] <= 0 || dims[2] <= 0) {
    VGGT_SLAM_THROW_INPUT(path.string() << ": dense map has a zero dimension");
  }
  const size_t count = static_cast<size_t>(dims[0] * dims[1] * dims[2]);
  if ((data.size() - offset) != count * sizeof(float)) {
    VGGT_SLAM_THROW_INPUT(path.string()
                          << ": " << dims[0] << "x" << dims[1] << "x" << dims[2]
                          << " dense map needs " << count * sizeof(float)
                          << " bytes of data, has " << data.size() - offset);
  }
  map.width = static_cast<int>(dims[0]);
  map.height = static_cast<int>(dims[1]);
  map.channels = static_cast<int>(dims[2]);
  map.values.resize(count);
  std::memcpy(map.values.data(), data.data() + offset, count * sizeof(float));
  return map;
}

bool NormalEstimationOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(step_px >= 1, step_px, ">= 1");
  VGGT_SLAM_CHECK_OPTION(smoothing_radius_px >= 0, smoothing_radius_px, ">= 0");
  VGGT_SLAM_CHECK_OPTION(
      max_relative_depth_jump > 0, max_relative_depth_jump, "> 0");
  return true;
}

DenseMap NormalMapFromDepth(const ImageF& depth,
                            const Eigen::Matrix3d& intrinsics,
                            const NormalEstimationOptions& options) {
  const int width = static_cast<int>(depth.cols());
  const int height = static_cast<int>(depth.rows());
  const Eigen::Matrix3d k_inv = intrinsics.inverse();
  const auto point = [&](int row, int col) -> Eigen::Vector3d {
    return static_cast<double>(depth(row, col)) *
           (k_inv * Eigen::Vector3d(col, row, 1.0));
  };
  const auto usable = [&](int row, int col, float centre) {
    if (row < 0 || col < 0 || row >= height || col >= width) return false;
    const float d = depth(row, col);
    return d > 0 && std::isfinite(d) &&
           std::abs(d - centre) <= options.max_relative_depth_jump * centre;
  };
  // Difference between the neighbours on either side, falling back to a
  // one-sided difference at borders and edges.
  const auto tangent =
      [&](int row, int col, int drow, int dcol, Eigen::Vector3d* out) {
        const float centre = depth(row, col);
        const int s = options.step_px;
        const bool after = usable(row + s * drow, col + s * dcol, centre);
        const bool before = usable(row - s * drow, col - s * dcol, centre);
        if (!after && !before) return false;
        const Eigen::Vector3d p_after =
            after ? point(row + s * drow, col + s * dcol) : point(row, col);
        const Eigen::Vector3d p_before =
            before ? point(row - s * drow, col - s * dcol) : point(row, col);
        *out = p_after - p_before;
        return true;
      };

  // Raw normals, then (optionally) their box average.
  std::vector<Eigen::Vector3d> raw(static_cast<size_t>(width) * height,
                                   Eigen::Vector3d::Zero());
  std::vector<char> valid(raw.size(), 0);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const float d = depth(row, col);
      if (!(d > 0) || !std::isfinite(d)) continue;
      Eigen::Vector3d along_u, along_v;
      if (!tangent(row, col, 0, 1, &along_u) ||
          !tangent(row, col, 1, 0, &along_v)) {
        continue;
      }
      // With x right and y down, v x u points towards the camera.
      Eigen::Vector3d normal = along_v.cross(along_u);
      const double norm = normal.norm();
      if (!(norm > 0)) continue;
      normal /= norm;
      if (normal.dot(point(row, col)) > 0) normal = -normal;
      raw[static_cast<size_t>(row) * width + col] = normal;
      valid[static_cast<size_t>(row) * width + col] = 1;
    }
  }

  DenseMap normals;
  normals.width = width;
  normals.height = height;
  normals.channels = 3;
  normals.values.assign(static_cast<size_t>(width) * height * 3, 0.0f);
  const int radius = options.smoothing_radius_px;
  // Integral images of the valid normals (summed area tables), so the box
  // average costs the same for every radius.
  const int stride = width + 1;
  std::vector<Eigen::Vector3d> sums(
      radius > 0 ? static_cast<size_t>(stride) * (height + 1) : 0,
      Eigen::Vector3d::Zero());
  if (radius > 0) {
    for (int row = 0; row < height; ++row) {
      Eigen::Vector3d row_sum = Eigen::Vector3d::Zero();
      for (int col = 0; col < width; ++col) {
        row_sum += raw[static_cast<size_t>(row) * width + col];
        sums[static_cast<size_t>(row + 1) * stride + col + 1] =
            sums[static_cast<size_t>(row) * stride + col + 1] + row_sum;
      }
    }
  }
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const size_t index = static_cast<size_t>(row) * width + col;
      if (!valid[index]) continue;
      Eigen::Vector3d normal = raw[index];
      if (radius > 0) {
        const int r0 = std::max(0, row - radius);
        const int r1 = std::min(height, row + radius + 1);
        const int c0 = std::max(0, col - radius);
        const int c1 = std::min(width, col + radius + 1);
        const auto at = [&](int r, int c) {
          return sums[static_cast<size_t>(r) * stride + c];
        };
        normal = at(r1, c1) - at(r0, c1) - at(r1, c0) + at(r0, c0);
        const double norm = normal.norm();
        if (!(norm > 0)) continue;
        normal /= norm;
      }
      for (int c = 0; c < 3; ++c) {
        normals.at(row, col, c) = static_cast<float>(normal[c]);
      }
    }
  }
  return normals;
}

}  // namespace vggt_slam
