#include "vggt_slam/pipeline/object_lifting.h"

#include <algorithm>
#include <cmath>

#include "vggt_slam/backend/reconstruction.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/pipeline/cache.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace fs = std::filesystem;

KeyframeLifter::KeyframeLifter(const fs::path& reconstruction,
                               const std::string& image_name) {
  const fs::path geometry_path = KeyframeGeometryPath(reconstruction);
  const std::vector<KeyframeGeometry> keyframes =
      ReadKeyframeGeometry(geometry_path);
  const auto found = std::find_if(
      keyframes.begin(), keyframes.end(), [&](const KeyframeGeometry& k) {
        return k.image_name == image_name;
      });
  if (found == keyframes.end()) {
    VGGT_SLAM_THROW_INPUT("'" << image_name << "' is not a keyframe of "
                              << reconstruction.string()
                              << " (the keyframes are listed in "
                              << geometry_path.string() << ")");
  }
  keyframe_ = *found;
  const fs::path cache =
      SubmapCachePath(reconstruction / "cache", keyframe_.submap);
  frame_ = ReadCachedFrame(cache, keyframe_.frame);
  if (frame_.depth.size() == 0 || !(frame_.depth.maxCoeff() > 0.0f)) {
    VGGT_SLAM_THROW_INPUT(cache.string()
                          << " has no depth for frame " << keyframe_.frame
                          << " (" << image_name << ")");
  }
  const ImageU8 file = ReadImage(keyframe_.image_path);
  image_ = ToRgbOnWhite(file);
  // The grid colours as the export takes them (grey when the image no
  // longer matches the grid).
  ImageU8 grid = PreprocessImageU8(file);
  if (grid.width == frame_.width() && grid.height == frame_.height()) {
    frame_.rgb = std::move(grid.pixels);
  } else {
    frame_.rgb.assign(static_cast<size_t>(frame_.width()) * frame_.height() * 3,
                      128);
  }
  const NetworkGridMapping mapping =
      ComputeNetworkGridMapping(image_.width,
                                image_.height,
                                frame_.width(),
                                frame_.height(),
                                keyframe_.image_path.string());
  original_pixel_of_grid_.resize(static_cast<size_t>(frame_.width()) *
                                 frame_.height());
  for (int v = 0; v < frame_.height(); ++v) {
    for (int u = 0; u < frame_.width(); ++u) {
      // The original pixel holding the grid pixel's centre.
      const Eigen::Vector2d xy = mapping.GridToOriginal(Eigen::Vector2d(u, v));
      const int x =
          std::clamp(static_cast<int>(std::floor(xy.x())), 0, image_.width - 1);
      const int y = std::clamp(
          static_cast<int>(std::floor(xy.y())), 0, image_.height - 1);
      original_pixel_of_grid_[static_cast<size_t>(v) * frame_.width() + u] =
          y * image_.width + x;
    }
  }
}

LiftedPoints KeyframeLifter::Lift(const ImageF& mask) const {
  if (mask.rows() != image_.height || mask.cols() != image_.width) {
    VGGT_SLAM_THROW_INPUT(
        "a mask of " << mask.cols() << "x" << mask.rows() << " for keyframe "
                     << keyframe_.image_name << " of " << image_.width << "x"
                     << image_.height << "; masks have the image's size");
  }
  // Pixels off the mask lose their depth, which WorldPoints skips.
  FramePrediction masked = frame_;
  LiftedPoints lifted;
  for (int v = 0; v < masked.height(); ++v) {
    for (int u = 0; u < masked.width(); ++u) {
      const int pixel =
          original_pixel_of_grid_[static_cast<size_t>(v) * masked.width() + u];
      if (mask.data()[pixel] > 0.5f) {
        ++lifted.num_mask_pixels;
      } else {
        masked.depth(v, u) = 0.0f;
      }
    }
  }
  lifted.points = WorldPoints(keyframe_.world_from_node,
                              masked,
                              keyframe_.confidence_threshold,
                              1,
                              &lifted.colors);
  return lifted;
}

}  // namespace vggt_slam
