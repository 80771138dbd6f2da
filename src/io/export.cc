#include "vggt_slam/io/export.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <ostream>
#include <sstream>
#include <system_error>
#include <unordered_map>

#include "vggt_slam/io/ply.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/statistics.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;

namespace {

constexpr uint8_t kGrey = 128;

std::string FrameLabel(const ExportInput& input, size_t index) {
  return "frame " + std::to_string(index) + " (" +
         input.frames[index].image_name + ")";
}

// A keyframe with the quantities every output needs, computed once.
struct PreparedFrame {
  const ExportFrame* frame = nullptr;
  Eigen::Matrix3d intrinsics;
  Eigen::Matrix3d intrinsics_inv;
  Eigen::Matrix3d cam_from_world_rotation;
  Eigen::Vector3d cam_from_world_translation;
  NetworkGridMapping mapping;

  int width() const { return frame->width(); }
  int height() const { return frame->height(); }
  bool Confident(int row, int col) const {
    return frame->depth(row, col) > 0 &&
           frame->confidence(row, col) > frame->confidence_threshold;
  }
  Eigen::Vector3d WorldPoint(double u, double v, double depth) const {
    return frame->world_from_cam *
           (depth * (intrinsics_inv * Eigen::Vector3d(u, v, 1.0)));
  }
  // Depth at a sub-pixel position: bilinear over the four surrounding
  // pixels when all are confident and within `tolerance` of `nearest`,
  // else `nearest` (the depth of the closest pixel).
  double DepthAt(const Eigen::Vector2d& uv,
                 double nearest,
                 double tolerance) const {
    const int col = static_cast<int>(std::floor(uv.x()));
    const int row = static_cast<int>(std::floor(uv.y()));
    if (col < 0 || row < 0 || col + 1 >= width() || row + 1 >= height()) {
      return nearest;
    }
    const double fx = uv.x() - col;
    const double fy = uv.y() - row;
    double sum = 0.0;
    for (int dr = 0; dr < 2; ++dr) {
      for (int dc = 0; dc < 2; ++dc) {
        if (!Confident(row + dr, col + dc)) return nearest;
        const double d = frame->depth(row + dr, col + dc);
        if (std::abs(d - nearest) > tolerance * nearest) return nearest;
        sum += (dr ? fy : 1 - fy) * (dc ? fx : 1 - fx) * d;
      }
    }
    return sum;
  }
  std::array<uint8_t, 3> Colour(int row, int col) const {
    if (frame->rgb.empty()) return {kGrey, kGrey, kGrey};
    const size_t index = (static_cast<size_t>(row) * width() + col) * 3;
    return {frame->rgb[index], frame->rgb[index + 1], frame->rgb[index + 2]};
  }
  // Grid pixel of a world point; false behind the camera.
  bool Project(const Eigen::Vector3d& world,
               Eigen::Vector2d* uv,
               double* depth) const {
    const Eigen::Vector3d in_cam =
        cam_from_world_rotation * world + cam_from_world_translation;
    if (!(in_cam.z() > 0)) return false;
    const Eigen::Vector3d pixel = intrinsics * in_cam;
    *uv = pixel.head<2>() / pixel.z();
    *depth = in_cam.z();
    return true;
  }
};

std::vector<PreparedFrame> PrepareFrames(const ExportInput& input,
                                         const ExportOptions& options) {
  std::vector<PreparedFrame> frames(input.frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const ExportFrame& frame = input.frames[i];
    PreparedFrame& prepared = frames[i];
    prepared.frame = &frame;
    prepared.intrinsics = frame.intrinsics / frame.intrinsics(2, 2);
    prepared.mapping = ComputeNetworkGridMapping(frame.original_width,
                                                 frame.original_height,
                                                 frame.width(),
                                                 frame.height(),
                                                 FrameLabel(input, i));
    const Rigid3d cam_from_world = frame.world_from_cam.inverse();
    prepared.cam_from_world_rotation = cam_from_world.linear();
    prepared.cam_from_world_translation = cam_from_world.translation();
  }
  if (options.single_camera) {
    // One camera for all: every output uses the same shared K so that they
    // stay consistent with the single COLMAP camera.
    std::vector<double> params[4];
    for (const PreparedFrame& frame : frames) {
      params[0].push_back(frame.intrinsics(0, 0));
      params[1].push_back(frame.intrinsics(1, 1));
      params[2].push_back(frame.intrinsics(0, 2));
      params[3].push_back(frame.intrinsics(1, 2));
    }
    Eigen::Matrix3d shared = Eigen::Matrix3d::Identity();
    shared(0, 0) = Median(params[0]);
    shared(1, 1) = Median(params[1]);
    shared(0, 2) = Median(params[2]);
    shared(1, 2) = Median(params[3]);
    for (PreparedFrame& frame : frames) frame.intrinsics = shared;
  }
  double max_relative_skew = 0.0;
  for (PreparedFrame& frame : frames) {
    frame.intrinsics_inv = frame.intrinsics.inverse();
    max_relative_skew =
        std::max(max_relative_skew,
                 std::abs(frame.intrinsics(0, 1) / frame.intrinsics(0, 0)));
  }
  if (max_relative_skew > 1e-3) {
    LogWarning("export: intrinsics have skew up to " +
               std::to_string(max_relative_skew) +
               " x fx; COLMAP's PINHOLE cameras drop it");
  }
  return frames;
}

// ------------------------------------------------------------- tracks --

struct Observation {
  int frame = 0;
  Eigen::Vector2d uv;  // grid pixel, centres at integers
};

struct Track {
  std::vector<Observation> observations;  // sorted by frame
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<uint8_t, 3> rgb{kGrey, kGrey, kGrey};
  double error_px = 0.0;  // original-image pixels
};

class CoverageGrid {
 public:
  CoverageGrid(int width, int height, int step)
      : step_(step),
        columns_((width + step - 1) / step),
        covered_(static_cast<size_t>(columns_) * ((height + step - 1) / step),
                 0) {}
  int columns() const { return columns_; }
  int rows() const { return static_cast<int>(covered_.size()) / columns_; }
  bool Covered(int cell_row, int cell_col) const {
    return covered_[static_cast<size_t>(cell_row) * columns_ + cell_col] != 0;
  }
  void CoverPixel(int row, int col) {
    covered_[static_cast<size_t>(row / step_) * columns_ + col / step_] = 1;
  }

 private:
  int step_;
  int columns_;
  std::vector<char> covered_;
};

std::vector<Track> LinkTracks(const std::vector<PreparedFrame>& frames,
                              const ExportOptions& options) {
  const int step = options.track_grid_step_px;
  const int num_frames = static_cast<int>(frames.size());
  std::vector<CoverageGrid> coverage;
  coverage.reserve(frames.size());
  for (const PreparedFrame& frame : frames) {
    coverage.emplace_back(frame.width(), frame.height(), step);
  }
  std::vector<Track> tracks;
  for (int i = 0; i < num_frames; ++i) {
    const PreparedFrame& seed_frame = frames[i];
    const int first = std::max(0, i - options.track_window_keyframes);
    const int last =
        std::min(num_frames - 1, i + options.track_window_keyframes);
    for (int cell_row = 0; cell_row < coverage[i].rows(); ++cell_row) {
      for (int cell_col = 0; cell_col < coverage[i].columns(); ++cell_col) {
        if (coverage[i].Covered(cell_row, cell_col)) continue;
        const int row =
            std::min(cell_row * step + step / 2, seed_frame.height() - 1);
        const int col =
            std::min(cell_col * step + step / 2, seed_frame.width() - 1);
        if (!seed_frame.Confident(row, col)) continue;
        coverage[i].CoverPixel(row, col);
        const Eigen::Vector3d seed =
            seed_frame.WorldPoint(col, row, seed_frame.frame->depth(row, col));
        Track track;
        track.observations.push_back({i, Eigen::Vector2d(col, row)});
        Eigen::Vector3d sum = seed;
        for (int j = first; j <= last; ++j) {
          if (j == i) continue;
          const PreparedFrame& other = frames[j];
          Eigen::Vector2d uv;
          double depth = 0.0;
          if (!other.Project(seed, &uv, &depth)) continue;
          const long other_col = std::lround(uv.x());
          const long other_row = std::lround(uv.y());
          if (other_col < 0 || other_row < 0 || other_col >= other.width() ||
              other_row >= other.height()) {
            continue;
          }
          const int r = static_cast<int>(other_row);
          const int c = static_cast<int>(other_col);
          if (!other.Confident(r, c)) continue;
          const double other_depth = other.frame->depth(r, c);
          if (std::abs(other_depth - depth) >
              options.track_depth_tolerance * depth) {
            continue;
          }
          track.observations.push_back({j, uv});
          coverage[j].CoverPixel(r, c);
          sum += other.WorldPoint(
              uv.x(),
              uv.y(),
              other.DepthAt(uv, other_depth, options.track_depth_tolerance));
        }
        if (track.observations.size() < 2) continue;
        std::sort(track.observations.begin(),
                  track.observations.end(),
                  [](const Observation& a, const Observation& b) {
                    return a.frame < b.frame;
                  });
        track.xyz = sum / static_cast<double>(track.observations.size());
        track.rgb = seed_frame.Colour(row, col);
        double error_sum = 0.0;
        for (const Observation& observation : track.observations) {
          const PreparedFrame& frame = frames[observation.frame];
          Eigen::Vector2d uv;
          double depth = 0.0;
          if (!frame.Project(track.xyz, &uv, &depth)) {
            error_sum = std::numeric_limits<double>::infinity();
            break;
          }
          error_sum += (frame.mapping.GridToOriginal(uv) -
                        frame.mapping.GridToOriginal(observation.uv))
                           .norm();
        }
        // The averaged point can in principle fall behind a camera; such a
        // track is not a valid COLMAP point.
        if (!std::isfinite(error_sum)) continue;
        track.error_px =
            error_sum / static_cast<double>(track.observations.size());
        tracks.push_back(std::move(track));
      }
    }
  }
  return tracks;
}

// Keeps exactly `limit` tracks spread uniformly over the list.
void Subsample(size_t limit, std::vector<Track>* tracks) {
  const size_t count = tracks->size();
  if (count <= limit) return;
  std::vector<Track> kept;
  kept.reserve(limit);
  for (size_t k = 0; k < count; ++k) {
    if ((k + 1) * limit / count > k * limit / count) {
      kept.push_back(std::move((*tracks)[k]));
    }
  }
  *tracks = std::move(kept);
}

// ---------------------------------------------------------- folders --

// A folder assembled under a temporary sibling name and renamed into place
// by Commit(); removed again if Commit() is never reached.
class StagedFolder {
 public:
  explicit StagedFolder(fs::path final_path)
      : final_(std::move(final_path)),
        temp_(final_.parent_path() / (final_.filename().string() + ".tmp." +
                                      std::to_string(::getpid()))) {
    std::error_code error;
    fs::remove_all(temp_, error);
    CreateWritableDirectory(temp_);
  }
  ~StagedFolder() {
    if (committed_) return;
    std::error_code error;
    fs::remove_all(temp_, error);
  }
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  const fs::path& path() const { return temp_; }
  void Commit() {
    std::error_code error;
    fs::remove_all(final_, error);
    if (error) {
      VGGT_SLAM_THROW_INPUT("cannot replace " << final_.string() << ": "
                                              << error.message());
    }
    fs::rename(temp_, final_, error);
    if (error) {
      VGGT_SLAM_THROW_INPUT("cannot move " << temp_.string() << " to "
                                           << final_.string() << ": "
                                           << error.message());
    }
    committed_ = true;
  }

 private:
  fs::path final_;
  fs::path temp_;
  bool committed_ = false;
};

void RemoveStale(const fs::path& path) {
  std::error_code error;
  fs::remove_all(path, error);
  if (error) {
    VGGT_SLAM_THROW_INPUT("cannot remove the previous output "
                          << path.string() << ": " << error.message());
  }
}

// ------------------------------------------------------------ models --

ColmapModel MakeModel(const ExportInput& input,
                      const std::vector<PreparedFrame>& frames,
                      const std::vector<Track>& tracks,
                      const ExportOptions& options,
                      bool grid_resolution) {
  ColmapModel model;
  for (size_t i = 0; i < frames.size(); ++i) {
    const PreparedFrame& frame = frames[i];
    const uint32_t camera_id =
        options.single_camera ? 1u : static_cast<uint32_t>(i + 1);
    if (model.cameras.count(camera_id) == 0) {
      ColmapCamera camera;
      camera.camera_id = camera_id;
      camera.model = ColmapCameraModel::kPinhole;
      if (grid_resolution) {
        camera.width = static_cast<uint64_t>(frame.width());
        camera.height = static_cast<uint64_t>(frame.height());
        camera.params = {frame.intrinsics(0, 0),
                         frame.intrinsics(1, 1),
                         frame.intrinsics(0, 2),
                         frame.intrinsics(1, 2)};
      } else {
        camera.width = static_cast<uint64_t>(frame.frame->original_width);
        camera.height = static_cast<uint64_t>(frame.frame->original_height);
        const std::array<double, 4> pinhole =
            PinholeAtOriginalResolution(frame.mapping, frame.intrinsics);
        camera.params.assign(pinhole.begin(), pinhole.end());
      }
      model.cameras.emplace(camera_id, camera);
    }
    ColmapImage image;
    image.image_id = static_cast<uint32_t>(i + 1);
    image.camera_id = camera_id;
    image.name = input.frames[i].image_name;
    image.SetCamFromWorld(input.frames[i].world_from_cam.inverse());
    model.images.emplace(image.image_id, std::move(image));
  }
  for (size_t k = 0; k < tracks.size(); ++k) {
    const Track& track = tracks[k];
    ColmapPoint3D point;
    point.point3D_id = k + 1;
    point.xyz = track.xyz;
    point.rgb = track.rgb;
    point.error = track.error_px;
    for (const Observation& observation : track.observations) {
      ColmapImage& image =
          model.images.at(static_cast<uint32_t>(observation.frame + 1));
      const Eigen::Vector2d xy =
          grid_resolution ? observation.uv
                          : frames[observation.frame].mapping.GridToOriginal(
                                observation.uv);
      point.track.push_back(
          {image.image_id, static_cast<uint32_t>(image.points2D.size())});
      image.points2D.push_back({xy, point.point3D_id});
    }
    model.points3D.emplace(point.point3D_id, std::move(point));
  }
  return model;
}

// -------------------------------------------------------------- dense --

class VoxelGrid {
 public:
  explicit VoxelGrid(double voxel_size) : voxel_size_(voxel_size) {}

  void Add(const Eigen::Vector3d& xyz,
           const std::array<uint8_t, 3>& rgb,
           float confidence) {
    uint64_t key = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double cell = std::floor(xyz[axis] / voxel_size_);
      // 21 bits per axis.
      if (!(std::abs(cell) < (1 << 20))) {
        VGGT_SLAM_THROW_INPUT("--voxel_size " << voxel_size_
                                              << " is too small for a scene "
                                                 "this large (more than 2^20 "
                                                 "voxels along an axis); use "
                                                 "a larger voxel size");
      }
      key = (key << 21) |
            static_cast<uint64_t>(static_cast<int64_t>(cell) + (1 << 20));
    }
    const auto [it, inserted] = index_.emplace(key, voxels_.size());
    if (inserted) voxels_.emplace_back();
    Voxel& voxel = voxels_[it->second];
    voxel.xyz_sum += xyz;
    for (int c = 0; c < 3; ++c) voxel.rgb_sum[c] += rgb[c];
    voxel.confidence_sum += confidence;
    ++voxel.count;
  }

  std::vector<ColoredPoint> Points() const {
    std::vector<ColoredPoint> points;
    points.reserve(voxels_.size());
    for (const Voxel& voxel : voxels_) {
      ColoredPoint point;
      point.xyz = (voxel.xyz_sum / voxel.count).cast<float>();
      for (int c = 0; c < 3; ++c) {
        point.rgb[c] = static_cast<uint8_t>(
            std::lround(static_cast<double>(voxel.rgb_sum[c]) / voxel.count));
      }
      point.confidence = static_cast<float>(voxel.confidence_sum / voxel.count);
      points.push_back(point);
    }
    return points;
  }

 private:
  struct Voxel {
    Eigen::Vector3d xyz_sum = Eigen::Vector3d::Zero();
    std::array<uint64_t, 3> rgb_sum{0, 0, 0};
    double confidence_sum = 0.0;
    uint64_t count = 0;
  };
  double voxel_size_;
  std::unordered_map<uint64_t, size_t> index_;
  std::vector<Voxel> voxels_;
};

template <typename Visit>
void ForEachDensePoint(const PreparedFrame& frame, const Visit& visit) {
  for (int row = 0; row < frame.height(); ++row) {
    for (int col = 0; col < frame.width(); ++col) {
      if (!frame.Confident(row, col)) continue;
      visit(frame.WorldPoint(col, row, frame.frame->depth(row, col)),
            frame.Colour(row, col),
            frame.frame->confidence(row, col));
    }
  }
}

size_t WriteDensePly(const std::vector<PreparedFrame>& frames,
                     const ExportOptions& options,
                     const fs::path& path) {
  if (options.voxel_size > 0) {
    VoxelGrid grid(options.voxel_size);
    for (const PreparedFrame& frame : frames) {
      ForEachDensePoint(
          frame,
          [&](const Eigen::Vector3d& xyz,
              const std::array<uint8_t, 3>& rgb,
              float confidence) { grid.Add(xyz, rgb, confidence); });
    }
    const std::vector<ColoredPoint> points = grid.Points();
    WritePointCloudPly(path, points);
    return points.size();
  }
  // Streamed frame by frame: a long run has far more points than fit in
  // memory comfortably.
  size_t count = 0;
  for (const PreparedFrame& frame : frames) {
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        count += frame.Confident(row, col);
      }
    }
  }
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        const std::string header = PointCloudPlyHeader(count);
        out.write(header.data(), static_cast<std::streamsize>(header.size()));
        std::string buffer;
        for (const PreparedFrame& frame : frames) {
          buffer.clear();
          ForEachDensePoint(frame,
                            [&](const Eigen::Vector3d& xyz,
                                const std::array<uint8_t, 3>& rgb,
                                float confidence) {
                              AppendPointCloudPlyRecord(
                                  {xyz.cast<float>(), rgb, confidence},
                                  &buffer);
                            });
          out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        }
      },
      true);
  return count;
}

// ---------------------------------------------------------------- mvs --

void CreateParentFolders(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path.parent_path(), error);
  if (error) {
    VGGT_SLAM_THROW_INPUT("cannot create " << path.parent_path().string()
                                           << ": " << error.message());
  }
}

void WriteGridImage(const PreparedFrame& frame,
                    const std::string& name,
                    const fs::path& path) {
  // OpenCV wraps without copying; the buffer is only read.
  const cv::Mat rgb(frame.height(),
                    frame.width(),
                    CV_8UC3,
                    const_cast<uint8_t*>(frame.frame->rgb.data()));
  cv::Mat bgr(frame.height(), frame.width(), CV_8UC3);
  cv::mixChannels(std::vector<cv::Mat>{rgb},
                  std::vector<cv::Mat>{bgr},
                  std::vector<int>{0, 2, 1, 1, 2, 0});
  std::string extension = ToLower(fs::path(name).extension().string());
  std::vector<uint8_t> encoded;
  bool ok = false;
  try {
    ok = !extension.empty() && cv::imencode(extension, bgr, encoded);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    VGGT_SLAM_THROW_INPUT("cannot encode the MVS image " << name
                                                         << " (unsupported "
                                                            "extension '"
                                                         << extension << "')");
  }
  CreateParentFolders(path);
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(encoded.data()),
                  static_cast<std::streamsize>(encoded.size()));
      },
      true);
}

void WriteMvsWorkspace(const ExportInput& input,
                       const std::vector<PreparedFrame>& frames,
                       const ColmapModel& grid_model,
                       const ExportOptions& options,
                       const fs::path& folder) {
  const fs::path sparse = folder / "sparse";
  const fs::path stereo = folder / "stereo";
  for (const fs::path& sub : {sparse,
                              stereo / "depth_maps",
                              stereo / "normal_maps",
                              folder / "images"}) {
    CreateWritableDirectory(sub);
  }
  WriteColmapModel(sparse, grid_model, ColmapFormat::kBinary);
  std::string fusion_cfg;
  std::string patch_match_cfg;
  for (size_t i = 0; i < frames.size(); ++i) {
    const PreparedFrame& frame = frames[i];
    const std::string& name = input.frames[i].image_name;
    WriteGridImage(frame, name, folder / "images" / name);
    // Only confident depth enters the workspace, and normals come from it
    // alone; COLMAP marks missing values with 0 in both maps.
    ImageF confident_depth = ImageF::Zero(frame.height(), frame.width());
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (frame.Confident(row, col)) {
          confident_depth(row, col) = frame.frame->depth(row, col);
        }
      }
    }
    const DenseMap normals =
        NormalMapFromDepth(confident_depth, frame.intrinsics, options.normals);
    DenseMap depth = DenseMapFromImage(confident_depth);
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (normals.at(row, col, 0) == 0 && normals.at(row, col, 1) == 0 &&
            normals.at(row, col, 2) == 0) {
          depth.at(row, col) = 0.0f;
        }
      }
    }
    const fs::path depth_path =
        stereo / "depth_maps" / (name + ".geometric.bin");
    const fs::path normal_path =
        stereo / "normal_maps" / (name + ".geometric.bin");
    CreateParentFolders(depth_path);
    CreateParentFolders(normal_path);
    WriteColmapDenseMap(depth_path, depth);
    WriteColmapDenseMap(normal_path, normals);
    fusion_cfg += name + "\n";
    // COLMAP's own default for a reference image without an explicit list:
    // the 20 most overlapping images by shared sparse points.
    patch_match_cfg += name + "\n__auto__, 20\n";
  }
  const auto write_text = [](const fs::path& path, const std::string& text) {
    WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
  };
  write_text(stereo / "fusion.cfg", fusion_cfg);
  write_text(stereo / "patch-match.cfg", patch_match_cfg);
}

SparseExport BuildSparse(const ExportInput& input,
                         const std::vector<PreparedFrame>& frames,
                         const ExportOptions& options) {
  std::vector<Track> tracks = LinkTracks(frames, options);
  Subsample(static_cast<size_t>(options.max_sparse_points), &tracks);
  SparseExport result;
  result.model = MakeModel(input, frames, tracks, options, false);
  result.grid_model = MakeModel(input, frames, tracks, options, true);
  return result;
}

bool IsRotation(const Eigen::Matrix3d& rotation) {
  return (rotation.transpose() * rotation - Eigen::Matrix3d::Identity())
                 .cwiseAbs()
                 .maxCoeff() < 1e-6 &&
         rotation.determinant() > 0;
}

}  // namespace

bool ExportOptions::Check(std::string* why) const {
  // The first three are named by their flags (`vggt-slam reconstruct`).
  VGGT_SLAM_CHECK_OPTION_NAMED(voxel_size >= 0 && std::isfinite(voxel_size),
                               "--voxel_size",
                               voxel_size,
                               ">= 0 (0 keeps every point)");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      max_sparse_points >= 1, "--max_sparse_points", max_sparse_points, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      trajectory_format == TrajectoryFormat::kTum ||
          trajectory_format == TrajectoryFormat::kKitti,
      "--trajectory_format",
      TrajectoryFormatName(trajectory_format),
      "tum or kitti");
  VGGT_SLAM_CHECK_OPTION(track_grid_step_px >= 1, track_grid_step_px, ">= 1");
  VGGT_SLAM_CHECK_OPTION(
      track_window_keyframes >= 1, track_window_keyframes, ">= 1");
  VGGT_SLAM_CHECK_OPTION(track_depth_tolerance > 0 && track_depth_tolerance < 1,
                         track_depth_tolerance,
                         "in (0, 1)");
  VGGT_SLAM_CHECK_NESTED_OPTIONS(normals);
  return true;
}

void CheckExportFolder(const fs::path& output, bool overwrite) {
  std::error_code error;
  if (fs::exists(output, error)) {
    if (!fs::is_directory(output, error)) {
      VGGT_SLAM_THROW_INPUT("output path " << output.string()
                                           << " exists and is not a folder");
    }
    if (!overwrite && !fs::is_empty(output, error)) {
      VGGT_SLAM_THROW_INPUT("output folder "
                            << output.string()
                            << " is not empty; choose another folder or pass "
                               "--overwrite 1 to replace its outputs");
    }
  }
  CreateWritableDirectory(output);
}

void ValidateExportInput(const ExportInput& input,
                         const ExportOptions& options) {
  if (input.frames.empty()) {
    VGGT_SLAM_THROW_INPUT(
        "nothing to export: the reconstruction has no "
        "keyframes");
  }
  std::unordered_map<std::string, size_t> names;
  for (size_t i = 0; i < input.frames.size(); ++i) {
    const ExportFrame& frame = input.frames[i];
    const std::string label = FrameLabel(input, i);
    if (frame.image_name.empty() ||
        std::any_of(frame.image_name.begin(),
                    frame.image_name.end(),
                    [](unsigned char c) { return std::isspace(c) != 0; })) {
      VGGT_SLAM_THROW_INPUT(label << ": image names must be non-empty and "
                                     "without whitespace (COLMAP's "
                                     "images.txt cannot hold them); rename "
                                     "the file");
    }
    const fs::path name_path(frame.image_name);
    if (name_path.is_absolute() ||
        std::any_of(name_path.begin(),
                    name_path.end(),
                    [](const fs::path& part) { return part == ".."; })) {
      VGGT_SLAM_THROW_INPUT(label << ": image names must be relative to "
                                     "--image_path and stay inside it");
    }
    if (const auto [it, inserted] = names.emplace(frame.image_name, i);
        !inserted) {
      VGGT_SLAM_THROW_INPUT(label << ": the same image as frame " << it->second
                                  << "; every keyframe must appear once");
    }
    if (!frame.world_from_cam.matrix().allFinite() ||
        !std::isfinite(frame.timestamp_s)) {
      VGGT_SLAM_THROW_INPUT(label << ": the pose or timestamp is not finite");
    }
    if (!IsRotation(frame.world_from_cam.linear()) ||
        frame.world_from_cam.matrix().row(3) !=
            Eigen::RowVector4d(0, 0, 0, 1)) {
      VGGT_SLAM_THROW_INPUT(label << ": world_from_cam is not a rigid motion "
                                     "(its rotation must be orthonormal with "
                                     "det +1)");
    }
    const Eigen::Matrix3d& k = frame.intrinsics;
    if (!k.allFinite() || !(k(2, 2) != 0) || k(1, 0) != 0 || k(2, 0) != 0 ||
        k(2, 1) != 0 || !(k(0, 0) / k(2, 2) > 0) || !(k(1, 1) / k(2, 2) > 0)) {
      VGGT_SLAM_THROW_INPUT(label << ": intrinsics must be finite and upper "
                                     "triangular with positive focal lengths");
    }
    if (frame.depth.size() == 0 ||
        frame.confidence.rows() != frame.depth.rows() ||
        frame.confidence.cols() != frame.depth.cols()) {
      VGGT_SLAM_THROW_INPUT(label << ": depth " << frame.depth.cols() << "x"
                                  << frame.depth.rows() << " and confidence "
                                  << frame.confidence.cols() << "x"
                                  << frame.confidence.rows()
                                  << " must be non-empty and of one size");
    }
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (!std::isfinite(frame.depth(row, col)) ||
            !std::isfinite(frame.confidence(row, col))) {
          VGGT_SLAM_THROW_INPUT(label << ": depth or confidence at pixel ("
                                      << col << ", " << row
                                      << ") is not finite");
        }
      }
    }
    if (!std::isfinite(frame.confidence_threshold)) {
      VGGT_SLAM_THROW_INPUT(label
                            << ": the confidence threshold is not finite");
    }
    const size_t pixels = static_cast<size_t>(frame.width()) * frame.height();
    if (!frame.rgb.empty() && frame.rgb.size() != pixels * 3) {
      VGGT_SLAM_THROW_INPUT(label << ": " << frame.rgb.size()
                                  << " colour bytes for a " << frame.width()
                                  << "x" << frame.height()
                                  << " grid (expected width*height*3)");
    }
    if (options.export_mvs && frame.rgb.empty()) {
      VGGT_SLAM_THROW_INPUT(label << ": --export_mvs needs the keyframe's "
                                     "colours for the workspace images");
    }
    if (options.export_mvs && !cv::haveImageWriter(frame.image_name)) {
      VGGT_SLAM_THROW_INPUT(label << ": --export_mvs cannot write an image "
                                     "with this file extension (use e.g. "
                                     ".jpg or .png)");
    }
    ComputeNetworkGridMapping(frame.original_width,
                              frame.original_height,
                              frame.width(),
                              frame.height(),
                              label);
    if (options.single_camera &&
        (frame.original_width != input.frames[0].original_width ||
         frame.original_height != input.frames[0].original_height ||
         frame.width() != input.frames[0].width() ||
         frame.height() != input.frames[0].height())) {
      VGGT_SLAM_THROW_INPUT(label << ": --single_camera 1 needs every image "
                                     "at one size, but this one differs from "
                                  << FrameLabel(input, 0));
    }
  }
}

SparseExport BuildSparseExport(const ExportInput& input,
                               const ExportOptions& options) {
  return BuildSparse(input, PrepareFrames(input, options), options);
}

ExportSummary Export(const ExportInput& input,
                     const ExportOptions& options,
                     const fs::path& output) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("export options: " << why);
  ValidateExportInput(input, options);
  CheckExportFolder(output, options.overwrite);

  const std::vector<PreparedFrame> frames = PrepareFrames(input, options);
  const SparseExport sparse_export = BuildSparse(input, frames, options);
  const ColmapModel& model = sparse_export.model;

  ExportSummary summary;
  summary.num_cameras = model.cameras.size();
  summary.num_images = model.images.size();
  summary.num_points3D = model.points3D.size();
  summary.num_observations = model.NumObservations();
  summary.mean_track_length = model.MeanTrackLength();
  for (const auto& [id, point] : model.points3D) {
    summary.mean_reprojection_error_px += point.error;
  }
  if (!model.points3D.empty()) {
    summary.mean_reprojection_error_px /=
        static_cast<double>(model.points3D.size());
  }

  // Outputs of an earlier run that this run does not rewrite would be
  // mistaken for its own.
  summary.trajectory_path =
      output / (options.trajectory_format == TrajectoryFormat::kTum
                    ? "trajectory_tum.txt"
                    : "trajectory_kitti.txt");
  if (options.overwrite) {
    for (const char* stale : {"trajectory_tum.txt", "trajectory_kitti.txt"}) {
      if (output / stale != summary.trajectory_path)
        RemoveStale(output / stale);
    }
    if (!options.export_mvs) RemoveStale(output / "mvs");
  }

  summary.sparse_path = output / "sparse" / "0";
  CreateWritableDirectory(output / "sparse");
  {
    StagedFolder sparse(summary.sparse_path);
    WriteColmapModel(sparse.path(), model, options.output_type);
    sparse.Commit();
  }

  summary.dense_ply_path = output / "dense" / "points.ply";
  CreateWritableDirectory(output / "dense");
  summary.num_dense_points =
      WriteDensePly(frames, options, summary.dense_ply_path);

  Trajectory trajectory;
  for (const ExportFrame& frame : input.frames) {
    trajectory.timestamps_s.push_back(frame.timestamp_s);
    trajectory.world_from_cam.push_back(frame.world_from_cam);
  }
  if (options.trajectory_format == TrajectoryFormat::kTum) {
    WriteTumTrajectory(summary.trajectory_path, trajectory);
  } else {
    WriteKittiTrajectory(summary.trajectory_path, trajectory);
  }

  if (options.export_mvs) {
    summary.mvs_path = output / "mvs";
    StagedFolder mvs(summary.mvs_path);
    WriteMvsWorkspace(
        input, frames, sparse_export.grid_model, options, mvs.path());
    mvs.Commit();
  }
  LogInfo("export: " + std::to_string(summary.num_images) + " images, " +
          std::to_string(summary.num_points3D) + " sparse points (mean track " +
          std::to_string(summary.mean_track_length) + "), " +
          std::to_string(summary.num_dense_points) + " dense points -> " +
          output.string());
  return summary;
}

}  // namespace vggt_slam
