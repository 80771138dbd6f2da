#include "vggt_slam/io/export.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>
#include <future>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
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
         input.cameras[index].image_name + ")";
}

// What every output needs of a keyframe's camera, computed once and kept for
// every keyframe; the grid size and its mapping are set when the keyframe's
// maps are read.
struct FrameGeometry {
  const ExportCamera* camera = nullptr;
  Eigen::Matrix3d intrinsics;
  Eigen::Matrix3d intrinsics_inv;
  Eigen::Matrix3d cam_from_world_rotation;
  Eigen::Vector3d cam_from_world_translation;
  int width = 0;  // of the grid
  int height = 0;
  NetworkGridMapping mapping;

  Eigen::Vector3d WorldPoint(double u, double v, double depth) const {
    return camera->world_from_cam *
           (depth * (intrinsics_inv * Eigen::Vector3d(u, v, 1.0)));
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

std::vector<FrameGeometry> PrepareGeometry(const ExportInput& input,
                                           const ExportOptions& options) {
  std::vector<FrameGeometry> frames(input.cameras.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const ExportCamera& camera = input.cameras[i];
    FrameGeometry& prepared = frames[i];
    prepared.camera = &camera;
    prepared.intrinsics = camera.intrinsics / camera.intrinsics(2, 2);
    const Rigid3d cam_from_world = camera.world_from_cam.inverse();
    prepared.cam_from_world_rotation = cam_from_world.linear();
    prepared.cam_from_world_translation = cam_from_world.translation();
  }
  if (options.single_camera) {
    // One camera for all: every output uses the same shared K so that they
    // stay consistent with the single COLMAP camera.
    std::vector<double> params[4];
    for (const FrameGeometry& frame : frames) {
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
    for (FrameGeometry& frame : frames) frame.intrinsics = shared;
  }
  double max_relative_skew = 0.0;
  for (FrameGeometry& frame : frames) {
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

// A keyframe whose maps are in memory: one of the window of the pass.
struct LoadedFrame {
  const FrameGeometry* geometry = nullptr;
  ExportMaps maps;
  // Sparse seed cells already observed by a track.
  CoverageGrid coverage;

  int width() const { return geometry->width; }
  int height() const { return geometry->height; }
  bool Confident(int row, int col) const {
    return maps.depth(row, col) > 0 &&
           maps.confidence(row, col) > geometry->camera->confidence_threshold;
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
        const double d = maps.depth(row + dr, col + dc);
        if (std::abs(d - nearest) > tolerance * nearest) return nearest;
        sum += (dr ? fy : 1 - fy) * (dc ? fx : 1 - fx) * d;
      }
    }
    return sum;
  }
  std::array<uint8_t, 3> Colour(int row, int col) const {
    if (maps.rgb.empty()) return {kGrey, kGrey, kGrey};
    const size_t index = (static_cast<size_t>(row) * width() + col) * 3;
    return {maps.rgb[index], maps.rgb[index + 1], maps.rgb[index + 2]};
  }
};

// The mapping of keyframe `index`'s grid onto its image. Throws InputError
// naming the frame for maps the export cannot use (export.h,
// ValidateExportInput).
NetworkGridMapping ValidatedGridMapping(const ExportInput& input,
                                        const ExportOptions& options,
                                        size_t index,
                                        const ExportMaps& maps,
                                        const FrameGeometry& first) {
  const ExportCamera& camera = input.cameras[index];
  const std::string label = FrameLabel(input, index);
  if (maps.depth.size() == 0 || maps.confidence.rows() != maps.depth.rows() ||
      maps.confidence.cols() != maps.depth.cols()) {
    VGGT_SLAM_THROW_INPUT(label << ": depth " << maps.depth.cols() << "x"
                                << maps.depth.rows() << " and confidence "
                                << maps.confidence.cols() << "x"
                                << maps.confidence.rows()
                                << " must be non-empty and of one size");
  }
  for (int row = 0; row < maps.height(); ++row) {
    for (int col = 0; col < maps.width(); ++col) {
      if (!std::isfinite(maps.depth(row, col)) ||
          !std::isfinite(maps.confidence(row, col))) {
        VGGT_SLAM_THROW_INPUT(label << ": depth or confidence at pixel (" << col
                                    << ", " << row << ") is not finite");
      }
    }
  }
  const size_t pixels = static_cast<size_t>(maps.width()) * maps.height();
  if (!maps.rgb.empty() && maps.rgb.size() != pixels * 3) {
    VGGT_SLAM_THROW_INPUT(label << ": " << maps.rgb.size()
                                << " colour bytes for a " << maps.width() << "x"
                                << maps.height()
                                << " grid (expected width*height*3)");
  }
  if (options.export_mvs && maps.rgb.empty()) {
    VGGT_SLAM_THROW_INPUT(label << ": --export_mvs needs the keyframe's "
                                   "colours for the workspace images");
  }
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(camera.original_width,
                                camera.original_height,
                                maps.width(),
                                maps.height(),
                                label);
  // Frame 0 is read first, so its grid size is known here.
  if (options.single_camera && index > 0 &&
      (camera.original_width != first.camera->original_width ||
       camera.original_height != first.camera->original_height ||
       maps.width() != first.width || maps.height() != first.height)) {
    VGGT_SLAM_THROW_INPUT(label << ": --single_camera 1 needs every image "
                                   "at one size, but this one differs from "
                                << FrameLabel(input, 0));
  }
  return mapping;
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

// An unnamed temporary file in `folder`: its name is removed as soon as it
// is open, so that nothing is left behind even by a killed process; the
// stream keeps the data until it is destroyed.
class ScratchFile {
 public:
  explicit ScratchFile(const fs::path& folder) {
    static int counter = 0;
    const fs::path path =
        folder / (".export.tmp." + std::to_string(::getpid()) + "." +
                  std::to_string(counter++));
    stream_.open(
        path,
        std::ios::in | std::ios::out | std::ios::trunc | std::ios::binary);
    if (!stream_) {
      VGGT_SLAM_THROW_INPUT("cannot create a temporary file in "
                            << folder.string()
                            << ": the folder does not exist or is not "
                               "writable");
    }
    std::error_code error;
    fs::remove(path, error);
    folder_ = folder;
  }

  std::iostream& stream() { return stream_; }
  // Ends writing and goes back to the start for reading.
  void Rewind() {
    stream_.flush();
    if (!stream_) {
      VGGT_SLAM_THROW_INPUT("writing a temporary file in "
                            << folder_.string() << " failed (disk full?)");
    }
    stream_.seekg(0);
  }

 private:
  std::fstream stream_;
  fs::path folder_;
};

template <typename T>
void Put(const T& value, std::ostream& out) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
void Get(std::istream& in, T* value) {
  in.read(reinterpret_cast<char*>(value), sizeof(T));
}

// Tracks leave memory as they are linked: a long run links far more than the
// max_sparse_points the model keeps, and which ones are kept depends on how
// many there are in all.
void WriteTrack(const Track& track, std::ostream& out) {
  Put(static_cast<uint32_t>(track.observations.size()), out);
  for (const Observation& observation : track.observations) {
    Put(static_cast<int32_t>(observation.frame), out);
    Put(observation.uv.x(), out);
    Put(observation.uv.y(), out);
  }
  for (int axis = 0; axis < 3; ++axis) Put(track.xyz[axis], out);
  out.write(reinterpret_cast<const char*>(track.rgb.data()), 3);
  Put(track.error_px, out);
}

Track ReadTrack(std::istream& in) {
  Track track;
  uint32_t size = 0;
  Get(in, &size);
  track.observations.resize(size);
  for (Observation& observation : track.observations) {
    int32_t frame = 0;
    Get(in, &frame);
    observation.frame = frame;
    Get(in, &observation.uv.x());
    Get(in, &observation.uv.y());
  }
  for (int axis = 0; axis < 3; ++axis) Get(in, &track.xyz[axis]);
  in.read(reinterpret_cast<char*>(track.rgb.data()), 3);
  Get(in, &track.error_px);
  VGGT_SLAM_CHECK(in.good(), "the export's temporary track file is short");
  return track;
}

// The keyframes whose maps are in memory, consecutive.
class FrameWindow {
 public:
  // The keyframe `index`, which must be in the window.
  LoadedFrame& at(int index) {
    VGGT_SLAM_CHECK(
        index >= first_ && index < first_ + static_cast<int>(frames_.size()),
        "keyframe " << index << " is outside the export's window [" << first_
                    << ", " << first_ + frames_.size() << ")");
    return frames_[index - first_];
  }
  void Push(LoadedFrame frame) { frames_.push_back(std::move(frame)); }
  // Releases the keyframes before `index`.
  void DropBefore(int index) {
    while (first_ < index && !frames_.empty()) {
      frames_.pop_front();
      ++first_;
    }
  }

 private:
  std::deque<LoadedFrame> frames_;
  int first_ = 0;
};

// The tracks seeded in keyframe `i` (every keyframe within the window must be
// loaded), appended to `out`; returns how many. The order is that of one
// loop over every keyframe: by seed keyframe, seed cell, then keyframe.
size_t LinkSeeds(int i,
                 int num_frames,
                 FrameWindow* window,
                 const ExportOptions& options,
                 std::ostream& out) {
  const int step = options.track_grid_step_px;
  const LoadedFrame& seed_frame = window->at(i);
  CoverageGrid& coverage = window->at(i).coverage;
  const int first = std::max(0, i - options.track_window_keyframes);
  const int last = std::min(num_frames - 1, i + options.track_window_keyframes);
  size_t count = 0;
  for (int cell_row = 0; cell_row < coverage.rows(); ++cell_row) {
    for (int cell_col = 0; cell_col < coverage.columns(); ++cell_col) {
      if (coverage.Covered(cell_row, cell_col)) continue;
      const int row =
          std::min(cell_row * step + step / 2, seed_frame.height() - 1);
      const int col =
          std::min(cell_col * step + step / 2, seed_frame.width() - 1);
      if (!seed_frame.Confident(row, col)) continue;
      coverage.CoverPixel(row, col);
      const Eigen::Vector3d seed = seed_frame.geometry->WorldPoint(
          col, row, seed_frame.maps.depth(row, col));
      Track track;
      track.observations.push_back({i, Eigen::Vector2d(col, row)});
      Eigen::Vector3d sum = seed;
      for (int j = first; j <= last; ++j) {
        if (j == i) continue;
        LoadedFrame& other = window->at(j);
        Eigen::Vector2d uv;
        double depth = 0.0;
        if (!other.geometry->Project(seed, &uv, &depth)) continue;
        const long other_col = std::lround(uv.x());
        const long other_row = std::lround(uv.y());
        if (other_col < 0 || other_row < 0 || other_col >= other.width() ||
            other_row >= other.height()) {
          continue;
        }
        const int r = static_cast<int>(other_row);
        const int c = static_cast<int>(other_col);
        if (!other.Confident(r, c)) continue;
        const double other_depth = other.maps.depth(r, c);
        if (std::abs(other_depth - depth) >
            options.track_depth_tolerance * depth) {
          continue;
        }
        track.observations.push_back({j, uv});
        other.coverage.CoverPixel(r, c);
        sum += other.geometry->WorldPoint(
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
        const FrameGeometry& frame = *window->at(observation.frame).geometry;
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
      WriteTrack(track, out);
      ++count;
    }
  }
  return count;
}

// Exactly `limit` of the `count` tracks in `in`, spread uniformly over them
// (all when there are no more).
std::vector<Track> ReadKeptTracks(std::istream& in,
                                  size_t count,
                                  size_t limit) {
  std::vector<Track> kept;
  kept.reserve(std::min(count, limit));
  for (size_t k = 0; k < count; ++k) {
    Track track = ReadTrack(in);
    if (count <= limit || (k + 1) * limit / count > k * limit / count) {
      kept.push_back(std::move(track));
    }
  }
  return kept;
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
                      const std::vector<FrameGeometry>& frames,
                      const std::vector<Track>& tracks,
                      const ExportOptions& options,
                      bool grid_resolution) {
  ColmapModel model;
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameGeometry& frame = frames[i];
    const uint32_t camera_id =
        options.single_camera ? 1u : static_cast<uint32_t>(i + 1);
    if (model.cameras.count(camera_id) == 0) {
      ColmapCamera camera;
      camera.camera_id = camera_id;
      camera.model = ColmapCameraModel::kPinhole;
      if (grid_resolution) {
        camera.width = static_cast<uint64_t>(frame.width);
        camera.height = static_cast<uint64_t>(frame.height);
        camera.params = {frame.intrinsics(0, 0),
                         frame.intrinsics(1, 1),
                         frame.intrinsics(0, 2),
                         frame.intrinsics(1, 2)};
      } else {
        camera.width = static_cast<uint64_t>(frame.camera->original_width);
        camera.height = static_cast<uint64_t>(frame.camera->original_height);
        const std::array<double, 4> pinhole =
            PinholeAtOriginalResolution(frame.mapping, frame.intrinsics);
        camera.params.assign(pinhole.begin(), pinhole.end());
      }
      model.cameras.emplace(camera_id, camera);
    }
    ColmapImage image;
    image.image_id = static_cast<uint32_t>(i + 1);
    image.camera_id = camera_id;
    image.name = input.cameras[i].image_name;
    image.SetCamFromWorld(input.cameras[i].world_from_cam.inverse());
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
void ForEachDensePoint(const LoadedFrame& frame, const Visit& visit) {
  for (int row = 0; row < frame.height(); ++row) {
    for (int col = 0; col < frame.width(); ++col) {
      if (!frame.Confident(row, col)) continue;
      visit(frame.geometry->WorldPoint(col, row, frame.maps.depth(row, col)),
            frame.Colour(row, col),
            frame.maps.confidence(row, col));
    }
  }
}

// The dense PLY, fed keyframe by keyframe. With voxel_size > 0 the voxel
// grid accumulates (its size is bounded by the scene, not by the number of
// keyframes); otherwise the records go to a scratch file until their count,
// which the header needs first, is known.
class DensePlyWriter {
 public:
  DensePlyWriter(const ExportOptions& options, const fs::path& scratch_folder) {
    if (options.voxel_size > 0) {
      grid_.emplace(options.voxel_size);
    } else {
      body_.emplace(scratch_folder);
    }
  }

  void Add(const LoadedFrame& frame) {
    if (grid_) {
      ForEachDensePoint(
          frame,
          [&](const Eigen::Vector3d& xyz,
              const std::array<uint8_t, 3>& rgb,
              float confidence) { grid_->Add(xyz, rgb, confidence); });
      return;
    }
    buffer_.clear();
    ForEachDensePoint(frame,
                      [&](const Eigen::Vector3d& xyz,
                          const std::array<uint8_t, 3>& rgb,
                          float confidence) {
                        AppendPointCloudPlyRecord(
                            {xyz.cast<float>(), rgb, confidence}, &buffer_);
                        ++count_;
                      });
    body_->stream().write(buffer_.data(),
                          static_cast<std::streamsize>(buffer_.size()));
    bytes_ += buffer_.size();
  }

  // Writes the PLY through WriteFileAtomically; returns its vertex count.
  size_t Write(const fs::path& path) {
    if (grid_) {
      const std::vector<ColoredPoint> points = grid_->Points();
      WritePointCloudPly(path, points);
      return points.size();
    }
    body_->Rewind();
    WriteFileAtomically(
        path,
        [&](std::ostream& out) {
          const std::string header = PointCloudPlyHeader(count_);
          out.write(header.data(), static_cast<std::streamsize>(header.size()));
          // In 1 MiB blocks: the stream's own buffer is a few KB, and the
          // body can be many GB.
          std::istream& body = body_->stream();
          std::vector<char> block(1 << 20);
          size_t copied = 0;
          while (body.read(block.data(),
                           static_cast<std::streamsize>(block.size())) ||
                 body.gcount() > 0) {
            out.write(block.data(), body.gcount());
            copied += static_cast<size_t>(body.gcount());
          }
          VGGT_SLAM_CHECK(copied == bytes_,
                          "the dense PLY's scratch file holds "
                              << copied << " bytes of " << bytes_);
        },
        true);
    return count_;
  }

 private:
  std::optional<VoxelGrid> grid_;
  std::optional<ScratchFile> body_;
  std::string buffer_;
  size_t count_ = 0;
  size_t bytes_ = 0;  // written to body_
};

// ---------------------------------------------------------------- mvs --

void CreateParentFolders(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path.parent_path(), error);
  if (error) {
    VGGT_SLAM_THROW_INPUT("cannot create " << path.parent_path().string()
                                           << ": " << error.message());
  }
}

void WriteGridImage(const LoadedFrame& frame,
                    const std::string& name,
                    const fs::path& path) {
  // OpenCV wraps without copying; the buffer is only read.
  const cv::Mat rgb(frame.height(),
                    frame.width(),
                    CV_8UC3,
                    const_cast<uint8_t*>(frame.maps.rgb.data()));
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

// The COLMAP dense workspace in `folder`, fed keyframe by keyframe; the
// model and the configuration files follow the last one.
class MvsWriter {
 public:
  MvsWriter(const ExportOptions& options, fs::path folder)
      : options_(options), folder_(std::move(folder)) {
    for (const fs::path& sub : {folder_ / "sparse",
                                stereo() / "depth_maps",
                                stereo() / "normal_maps",
                                folder_ / "images"}) {
      CreateWritableDirectory(sub);
    }
  }

  void Add(const LoadedFrame& frame, const std::string& name) {
    WriteGridImage(frame, name, folder_ / "images" / name);
    // Only confident depth enters the workspace, and normals come from it
    // alone; COLMAP marks missing values with 0 in both maps.
    ImageF confident_depth = ImageF::Zero(frame.height(), frame.width());
    for (int row = 0; row < frame.height(); ++row) {
      for (int col = 0; col < frame.width(); ++col) {
        if (frame.Confident(row, col)) {
          confident_depth(row, col) = frame.maps.depth(row, col);
        }
      }
    }
    const DenseMap normals = NormalMapFromDepth(
        confident_depth, frame.geometry->intrinsics, options_.normals);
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
        stereo() / "depth_maps" / (name + ".geometric.bin");
    const fs::path normal_path =
        stereo() / "normal_maps" / (name + ".geometric.bin");
    CreateParentFolders(depth_path);
    CreateParentFolders(normal_path);
    WriteColmapDenseMap(depth_path, depth);
    WriteColmapDenseMap(normal_path, normals);
    fusion_cfg_ += name + "\n";
    // COLMAP's own default for a reference image without an explicit list:
    // the 20 most overlapping images by shared sparse points.
    patch_match_cfg_ += name + "\n__auto__, 20\n";
  }

  void Finish(const ColmapModel& grid_model) const {
    WriteColmapModel(folder_ / "sparse", grid_model, ColmapFormat::kBinary);
    const auto write_text = [](const fs::path& path, const std::string& text) {
      WriteFileAtomically(path, [&](std::ostream& out) { out << text; });
    };
    write_text(stereo() / "fusion.cfg", fusion_cfg_);
    write_text(stereo() / "patch-match.cfg", patch_match_cfg_);
  }

 private:
  fs::path stereo() const { return folder_ / "stereo"; }

  const ExportOptions& options_;
  fs::path folder_;
  // A line or two per keyframe: small next to its cameras.
  std::string fusion_cfg_;
  std::string patch_match_cfg_;
};

// ------------------------------------------------------------ stream --

// The one pass over the keyframes: reads each keyframe's maps once, in
// order, hands them to `visit` and links the tracks seeded in each keyframe
// as soon as the window of keyframes around it is loaded. Tracks wait in a
// scratch file in `scratch_folder` until their number is known; the ones
// the model keeps come back.
struct StreamedTracks {
  std::vector<FrameGeometry> geometry;
  std::vector<Track> kept;
};

StreamedTracks StreamKeyframes(
    const ExportInput& input,
    const ExportOptions& options,
    const fs::path& scratch_folder,
    const std::function<void(size_t, const LoadedFrame&)>& visit) {
  std::vector<FrameGeometry> geometry = PrepareGeometry(input, options);
  const int num_frames = static_cast<int>(geometry.size());
  const int window_keyframes = options.track_window_keyframes;
  ScratchFile tracks(scratch_folder);
  size_t num_tracks = 0;
  FrameWindow window;
  const auto link = [&](int seed) {
    num_tracks +=
        LinkSeeds(seed, num_frames, &window, options, tracks.stream());
    // The next seed needs no keyframe before its own window.
    window.DropBefore(seed + 1 - window_keyframes);
  };
  // The next keyframe's maps are read (in reconstruct: the cache file, the
  // image's decoding and resizing) on another thread while this one is
  // processed; the calls stay one at a time and in order.
  const auto load = [&input](size_t index) { return input.load_maps(index); };
  std::future<ExportMaps> next;
  if (num_frames > 0) next = std::async(std::launch::async, load, 0);
  for (int k = 0; k < num_frames; ++k) {
    ExportMaps maps = next.get();
    if (k + 1 < num_frames) {
      next = std::async(std::launch::async, load, k + 1);
    }
    FrameGeometry& frame = geometry[k];
    frame.mapping =
        ValidatedGridMapping(input, options, k, maps, geometry.front());
    frame.width = maps.width();
    frame.height = maps.height();
    const CoverageGrid coverage(
        frame.width, frame.height, options.track_grid_step_px);
    window.Push({&frame, std::move(maps), coverage});
    visit(k, window.at(k));
    if (k >= window_keyframes) link(k - window_keyframes);
  }
  for (int seed = std::max(0, num_frames - window_keyframes); seed < num_frames;
       ++seed) {
    link(seed);
  }
  tracks.Rewind();
  StreamedTracks result;
  result.kept = ReadKeptTracks(tracks.stream(),
                               num_tracks,
                               static_cast<size_t>(options.max_sparse_points));
  result.geometry = std::move(geometry);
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
  if (input.cameras.empty()) {
    VGGT_SLAM_THROW_INPUT(
        "nothing to export: the reconstruction has no "
        "keyframes");
  }
  VGGT_SLAM_CHECK(static_cast<bool>(input.load_maps),
                  "export input without a map reader");
  std::unordered_map<std::string, size_t> names;
  for (size_t i = 0; i < input.cameras.size(); ++i) {
    const ExportCamera& frame = input.cameras[i];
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
    if (!std::isfinite(frame.confidence_threshold)) {
      VGGT_SLAM_THROW_INPUT(label
                            << ": the confidence threshold is not finite");
    }
    if (options.export_mvs && !cv::haveImageWriter(frame.image_name)) {
      VGGT_SLAM_THROW_INPUT(label << ": --export_mvs cannot write an image "
                                     "with this file extension (use e.g. "
                                     ".jpg or .png)");
    }
  }
}

SparseExport BuildSparseExport(const ExportInput& input,
                               const ExportOptions& options) {
  const StreamedTracks streamed =
      StreamKeyframes(input,
                      options,
                      fs::temp_directory_path(),
                      [](size_t, const LoadedFrame&) {});
  SparseExport result;
  result.model =
      MakeModel(input, streamed.geometry, streamed.kept, options, false);
  result.grid_model =
      MakeModel(input, streamed.geometry, streamed.kept, options, true);
  return result;
}

ExportSummary Export(const ExportInput& input,
                     const ExportOptions& options,
                     const fs::path& output) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("export options: " << why);
  ValidateExportInput(input, options);
  CheckExportFolder(output, options.overwrite);

  ExportSummary summary;
  // Everything the pass writes is staged: a keyframe that fails on reading
  // leaves no output behind.
  std::optional<StagedFolder> mvs_folder;
  std::optional<MvsWriter> mvs;
  if (options.export_mvs) {
    summary.mvs_path = output / "mvs";
    mvs_folder.emplace(summary.mvs_path);
    mvs.emplace(options, mvs_folder->path());
  }
  DensePlyWriter dense(options, output);
  StreamedTracks streamed = StreamKeyframes(
      input, options, output, [&](size_t i, const LoadedFrame& frame) {
        dense.Add(frame);
        if (mvs) mvs->Add(frame, input.cameras[i].image_name);
      });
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
    // One model in memory at a time (the grid model follows for the MVS
    // workspace): with long tracks each is several times the tracks' size.
    const ColmapModel model =
        MakeModel(input, streamed.geometry, streamed.kept, options, false);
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
    StagedFolder sparse(summary.sparse_path);
    WriteColmapModel(sparse.path(), model, options.output_type);
    sparse.Commit();
  }

  summary.dense_ply_path = output / "dense" / "points.ply";
  CreateWritableDirectory(output / "dense");
  summary.num_dense_points = dense.Write(summary.dense_ply_path);

  Trajectory trajectory;
  for (const ExportCamera& camera : input.cameras) {
    trajectory.timestamps_s.push_back(camera.timestamp_s);
    trajectory.world_from_cam.push_back(camera.world_from_cam);
  }
  if (options.trajectory_format == TrajectoryFormat::kTum) {
    WriteTumTrajectory(summary.trajectory_path, trajectory);
  } else {
    WriteKittiTrajectory(summary.trajectory_path, trajectory);
  }

  if (mvs) {
    mvs->Finish(
        MakeModel(input, streamed.geometry, streamed.kept, options, true));
    mvs_folder->Commit();
  }
  LogInfo("export: " + std::to_string(summary.num_images) + " images, " +
          std::to_string(summary.num_points3D) + " sparse points (mean track " +
          std::to_string(summary.mean_track_length) + "), " +
          std::to_string(summary.num_dense_points) + " dense points -> " +
          output.string());
  return summary;
}

}  // namespace vggt_slam
