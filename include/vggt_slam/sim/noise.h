// The error model of the submap simulator: what separates a simulated VGGT
// prediction from the ground truth. docs/simulator.md explains each term and
// where its value comes from.
//
// A submap's prediction is built in four steps (all "sigma" are standard
// deviations of zero-mean Gaussians, "log" ones act multiplicatively):
//  1. Scale: the submap's unit is the median true depth of its frame 0 times
//     exp(N(0, scale_log_sigma)) metres (VGGT normalises every submap to its
//     own arbitrary scale).
//  2. Calibration distortion: the submap reconstructs the world stretched
//     laterally in frame 0's camera by 1 / a_x, 1 / a_y with
//     log a_x = g + h / 2, log a_y = g - h / 2, g ~ N(0, focal_log_sigma),
//     h ~ N(0, focal_aspect_log_sigma). Frame 0 then reports focal lengths
//     a_x f_x, a_y f_y with unchanged projections. Every frame's poses, K and
//     depth are those of this consistently distorted reconstruction, except
//     that K keeps VGGT's form (zero skew, principal point at the centre).
//  3. Pose drift: cam_from_world of frame j is left-multiplied by a random
//     walk D_j = d_j D_{j-1}, D_0 = I, whose steps d_j rotate by
//     N(0, rotation_step_sigma_deg^2) per axis and translate by
//     N(0, translation_step_sigma^2) per axis in submap units (i.e. as a
//     fraction of the median depth of frame 0).
//  4. Per frame: focal lengths times exp(N(0, focal_frame_log_sigma)) each;
//     depth times exp(b + S(u, v) + n(u, v)) with a per-frame bias
//     b ~ N(0, depth_frame_log_sigma), a smooth field S bilinearly
//     interpolated from a depth_field_cells_x x depth_field_cells_y grid of
//     N(0, depth_smooth_log_sigma) values, white noise
//     n ~ N(0, depth_pixel_log_sigma), and with probability
//     depth_outlier_fraction an outlier: n ~ U(-depth_outlier_log_range,
//     +depth_outlier_log_range) instead.
// Confidence: C = 1 + confidence_peak * min(1, (m /
// d)^confidence_depth_exponent)
//   * exp(-|n| / confidence_error_log_scale), where d is the true depth and m
// the frame's median true depth; pixels without a true depth get C = 1 (the
// lowest value VGGT's 1 + exp(x) activation can produce) and a filled-in depth.
#pragma once

#include <string>

namespace vggt_slam {

struct SimNoiseOptions {
  // Name of the preset these values came from ("none", "vggt", "custom").
  std::string preset = "none";

  // 1. Submap scale jitter (log-normal factor on the median-depth unit).
  double scale_log_sigma = 0.0;
  // 2. Per-submap focal-length error (log), shared by its frames.
  double focal_log_sigma = 0.0;
  // 2. Per-submap aspect error (log of a_x / a_y).
  double focal_aspect_log_sigma = 0.0;
  // 3. Drift: rotation per keyframe step, degrees per axis.
  double rotation_step_sigma_deg = 0.0;
  // 3. Drift: translation per keyframe step, fraction of the submap unit.
  double translation_step_sigma = 0.0;
  // 4. Per-frame focal jitter (log), independent for f_x and f_y.
  double focal_frame_log_sigma = 0.0;
  // 4. Per-frame depth scale bias (log).
  double depth_frame_log_sigma = 0.0;
  // 4. Smooth depth error field amplitude (log).
  double depth_smooth_log_sigma = 0.0;
  // 4. Control points of the smooth field across and down the image.
  int depth_field_cells_x = 4;
  int depth_field_cells_y = 3;
  // 4. Per-pixel white depth noise (log).
  double depth_pixel_log_sigma = 0.0;
  // 4. Fraction of pixels with a gross depth error.
  double depth_outlier_fraction = 0.0;
  // 4. Half-range of an outlier's log depth error.
  double depth_outlier_log_range = 0.3;
  // Confidence: peak height above VGGT's floor of 1.
  double confidence_peak = 4.0;
  // Confidence: how fast it falls with distance beyond the median depth.
  double confidence_depth_exponent = 1.0;
  // Confidence: log depth error at which it has fallen by 1/e.
  double confidence_error_log_scale = 0.02;

  // Noise-free predictions (only the arbitrary submap scale remains).
  static SimNoiseOptions None();
  // Errors of the size VGGT makes on indoor video (docs/simulator.md).
  static SimNoiseOptions Vggt();
  // "none" or "vggt"; throws InputError naming `option` otherwise.
  static SimNoiseOptions FromPreset(const std::string& name,
                                    const std::string& option);

  // True when every error term is zero.
  bool IsNoiseFree() const;
  bool Check(std::string* why) const;
};

}  // namespace vggt_slam
