// The ground truth the simulator works from: a sequence of frames with
// camera-to-world poses, one true pinhole camera on VGGT's input grid, and a
// true depth map per frame (real RGB-D depth resampled onto the grid, or
// ray-cast from a synthetic scene).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/sim/scene.h"

namespace vggt_slam {

// VGGT's input grid for an image (METHOD.md §3, "crop" mode): width 518,
// height scaled by the same factor and rounded to a multiple of 14, then
// centre-cropped to 518 when taller. E.g. 640x480 -> 518x392.
struct NetworkGrid {
  int width = 0;
  int height = 0;
  double scale_x = 1.0;  // grid pixels per image pixel, horizontally
  double scale_y = 1.0;  // and vertically (the rounding makes them differ)

  // Throws InputError for non-positive sizes.
  static NetworkGrid ForImage(int image_width, int image_height);
};

// The true camera on the grid: focal lengths of the image camera times the
// grid scales, principal point at the grid centre (W/2, H/2) as VGGT assumes.
Eigen::Matrix3d GridIntrinsics(const Eigen::Matrix3d& image_intrinsics,
                               const NetworkGrid& grid);

enum class DatasetFormat { kSevenScenes, kTum };
// "7scenes" or "tum"; throws InputError naming `option` otherwise.
DatasetFormat ParseDatasetFormat(const std::string& name,
                                 const std::string& option);
const char* DatasetFormatName(DatasetFormat format);

struct SimFrame {
  double timestamp_s = 0.0;
  std::string name;  // image file name relative to the dataset, or virtual
  Rigid3d world_from_cam = Rigid3d::Identity();
  std::filesystem::path image_path;  // empty when there is no image
  std::filesystem::path depth_path;  // empty for synthetic scenes
};

class SimSequence {
 public:
  // Poses only: depth is ray-cast from `scene` through the camera
  // `image_intrinsics` of an image_width x image_height sensor (TUM's
  // 640x480, f = 525 px by default, see TumDefaultIntrinsics). Frame names
  // are "<timestamp>.png" (virtual). Throws InputError for an empty
  // trajectory.
  static SimSequence FromTrajectory(const Trajectory& trajectory,
                                    const SyntheticScene& scene,
                                    const Eigen::Matrix3d& image_intrinsics,
                                    int image_width,
                                    int image_height);

  // An RGB-D dataset folder:
  //  * 7scenes: frame-NNNNNN.color.{jpg,png}, frame-NNNNNN.depth.png (16-bit
  //    millimetres, 0 and 65535 invalid), frame-NNNNNN.pose.txt (4x4
  //    camera-to-world) and camera-intrinsics.txt (3x3); timestamps are the
  //    frame numbers.
  //  * tum: rgb.txt and depth.txt ("timestamp path" lines), groundtruth.txt
  //    (TUM trajectory), 16-bit depth in 1/5000 m with 0 invalid; intrinsics
  //    from camera-intrinsics.txt when present, else TumDefaultIntrinsics().
  //    Each colour frame takes the nearest depth map within 0.02 s and the
  //    nearest ground-truth pose within 0.01 s (evo's default tolerance, so
  //    that evaluating against groundtruth.txt picks the same pose); frames
  //    without both are skipped (counted in num_skipped_frames()).
  // Depth maps must have the colour images' size. Throws InputError naming
  // the file and what is wrong.
  static SimSequence FromDataset(const std::filesystem::path& folder,
                                 DatasetFormat format);

  size_t size() const { return frames_.size(); }
  const SimFrame& frame(size_t index) const { return frames_.at(index); }
  const std::vector<SimFrame>& frames() const { return frames_; }
  // True camera on the network grid (centred principal point).
  const Eigen::Matrix3d& grid_intrinsics() const { return grid_intrinsics_; }
  const NetworkGrid& grid() const { return grid_; }
  bool has_images() const { return has_images_; }
  bool is_synthetic() const { return scene_ != nullptr; }
  int num_skipped_frames() const { return num_skipped_frames_; }
  // "trajectory", "7scenes" or "tum".
  const std::string& source() const { return source_; }

  // True z-depth in metres on the grid for frame `index`; 0 where unknown.
  // Real depth is resampled through the grid camera: bilinear where the four
  // neighbouring depth pixels are valid and within 2 % of each other (no
  // depth edge), else the nearest pixel, else unknown.
  ImageF TrueDepth(size_t index) const;
  // Points (metres, in the frame's camera) of the pixels with known true
  // depth on a grid of every `stride`-th pixel in both directions; for
  // synthetic scenes only those rays are cast.
  std::vector<Eigen::Vector3d> TruePointsInCamera(size_t index,
                                                  int stride) const;
  // The colour image resampled onto the grid (RGB, row-major, bilinear);
  // empty without images. Throws InputError when the image cannot be read.
  std::vector<uint8_t> GridRgb(size_t index) const;

 private:
  SimSequence() = default;
  void PrepareResampling(const Eigen::Matrix3d& image_intrinsics,
                         int image_width,
                         int image_height);

  std::string source_;
  std::vector<SimFrame> frames_;
  NetworkGrid grid_;
  Eigen::Matrix3d grid_intrinsics_ = Eigen::Matrix3d::Identity();
  bool has_images_ = false;
  int num_skipped_frames_ = 0;
  std::shared_ptr<const SyntheticScene> scene_;
  // Real depth: scale to metres, and the image coordinates of every grid
  // pixel centre (row-major, x then y).
  double depth_m_per_unit_ = 0.001;
  int image_width_ = 0;
  int image_height_ = 0;
  std::vector<float> image_coordinates_;
};

// TUM RGB-D's recommended intrinsics for its registered 640x480 depth
// (fx = fy = 525, cx = 319.5, cy = 239.5).
Eigen::Matrix3d TumDefaultIntrinsics();

}  // namespace vggt_slam
