#include "vggt_slam/sim/noise.h"

#include <cmath>
#include <sstream>
#include <utility>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {

SimNoiseOptions SimNoiseOptions::None() { return SimNoiseOptions(); }

// Why these values: docs/simulator.md, section "The vggt preset".
SimNoiseOptions SimNoiseOptions::Vggt() {
  SimNoiseOptions noise;
  noise.preset = "vggt";
  noise.scale_log_sigma = 0.1;
  noise.focal_log_sigma = 0.03;
  noise.focal_aspect_log_sigma = 0.01;
  noise.rotation_step_sigma_deg = 0.15;
  noise.translation_step_sigma = 0.003;
  noise.focal_frame_log_sigma = 0.005;
  noise.depth_frame_log_sigma = 0.01;
  noise.depth_smooth_log_sigma = 0.02;
  noise.depth_pixel_log_sigma = 0.01;
  noise.depth_outlier_fraction = 0.02;
  return noise;
}

SimNoiseOptions SimNoiseOptions::FromPreset(const std::string& name,
                                            const std::string& option) {
  const std::string lower = ToLower(name);
  if (lower == "none") return None();
  if (lower == "vggt") return Vggt();
  VGGT_SLAM_THROW_INPUT(option << ": unknown noise preset '" << name
                               << "'; valid: none, vggt");
}

bool SimNoiseOptions::IsNoiseFree() const {
  return scale_log_sigma == 0.0 && focal_log_sigma == 0.0 &&
         focal_aspect_log_sigma == 0.0 && rotation_step_sigma_deg == 0.0 &&
         translation_step_sigma == 0.0 && focal_frame_log_sigma == 0.0 &&
         depth_frame_log_sigma == 0.0 && depth_smooth_log_sigma == 0.0 &&
         depth_pixel_log_sigma == 0.0 && depth_outlier_fraction == 0.0;
}

namespace {

// What every sigma-like parameter must be.
constexpr char kSigma[] = "a finite number >= 0";

}  // namespace

bool SimNoiseOptions::Check(std::string* why) const {
  const std::pair<const char*, double> sigmas[] = {
      {"scale_log_sigma", scale_log_sigma},
      {"focal_log_sigma", focal_log_sigma},
      {"focal_aspect_log_sigma", focal_aspect_log_sigma},
      {"rotation_step_sigma_deg", rotation_step_sigma_deg},
      {"translation_step_sigma", translation_step_sigma},
      {"focal_frame_log_sigma", focal_frame_log_sigma},
      {"depth_frame_log_sigma", depth_frame_log_sigma},
      {"depth_smooth_log_sigma", depth_smooth_log_sigma},
      {"depth_pixel_log_sigma", depth_pixel_log_sigma},
      {"depth_outlier_log_range", depth_outlier_log_range},
      {"confidence_depth_exponent", confidence_depth_exponent}};
  for (const auto& [name, value] : sigmas) {
    VGGT_SLAM_CHECK_OPTION_NAMED(
        value >= 0.0 && std::isfinite(value), name, value, kSigma);
  }
  VGGT_SLAM_CHECK_OPTION(
      depth_outlier_fraction >= 0.0 && depth_outlier_fraction <= 1.0,
      depth_outlier_fraction,
      "in [0, 1]");
  VGGT_SLAM_CHECK_OPTION(depth_field_cells_x >= 1, depth_field_cells_x, ">= 1");
  VGGT_SLAM_CHECK_OPTION(depth_field_cells_y >= 1, depth_field_cells_y, ">= 1");
  VGGT_SLAM_CHECK_OPTION(
      confidence_peak > 0.0 && std::isfinite(confidence_peak),
      confidence_peak,
      "a finite number > 0");
  VGGT_SLAM_CHECK_OPTION(
      confidence_error_log_scale > 0.0, confidence_error_log_scale, "> 0");
  return true;
}

}  // namespace vggt_slam
