// A keyframe's pixels under a mask, as world points of a finished
// reconstruction: the keyframe's cached depth and confidence (cache.h) put
// into the world through its submap's optimised SL(4) homography
// (keyframe_geometry.h, backend/reconstruction.h's WorldPoints), keeping only
// confident pixels, exactly the points the export writes to
// dense/points.ply for those pixels (docs/detection.md).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/pipeline/keyframe_geometry.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

struct LiftedPoints {
  std::vector<Eigen::Vector3d> points;         // world frame
  std::vector<std::array<uint8_t, 3>> colors;  // RGB of the network grid
  int num_mask_pixels = 0;  // grid pixels under the mask (before confidence)
};

// One keyframe of a reconstruction, loaded once for any number of masks.
class KeyframeLifter {
 public:
  // Reads OUT/cache/keyframes.json, the keyframe's cached frame and its
  // image file. Throws InputError (one line) for a reconstruction without
  // them, an unknown `image_name` (listing how to find the names) or a
  // cached frame without depth.
  KeyframeLifter(const std::filesystem::path& reconstruction,
                 const std::string& image_name);

  const KeyframeGeometry& keyframe() const { return keyframe_; }
  // The keyframe's image file as RGB, the size masks must have.
  const ImageU8& image() const { return image_; }

  // World points of the confident grid pixels whose centre falls on a mask
  // pixel > 0.5 (a probability or a 0/1 mask). `mask` is
  // image().height x image().width; throws InputError otherwise.
  LiftedPoints Lift(const ImageF& mask) const;

 private:
  KeyframeGeometry keyframe_;
  FramePrediction frame_;  // cached depth and confidence, grid colours
  ImageU8 image_;
  std::vector<int> original_pixel_of_grid_;  // row-major index per grid pixel
};

}  // namespace vggt_slam
