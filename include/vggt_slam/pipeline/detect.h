// Open-set detection, the 3-D half of `vggt-slam query` (METHOD.md §7,
// docs/detection.md): a text-prompted segmenter finds every instance of the
// text in the chosen keyframes, each kept instance's confident pixels are
// lifted to world points (object_lifting.h), outliers are dropped and an
// oriented box is fitted (objects/box.h). Writes detections.json, a PLY of
// the object points with the box edges, and a PNG of the keyframes with
// the masks and scores drawn.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/objects/box.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

// One instance as a segmenter predicts it. The mask is given as logits on
// the segmenter's own grid, which spans the whole image (pixel corners to
// pixel corners, as torch's interpolate with align_corners=False resizes
// it): SAM 3 gives 288 x 288 logits for its 1008 x 1008 input; a segmenter
// working at the image's size gives logits of that size.
struct SegmentedInstance {
  ImageF mask_logits;
  float score = 0.0f;  // the instance's probability, in [0, 1]
};

struct Segmentation {
  std::vector<SegmentedInstance> instances;
  // The probability that the text's concept is in the image at all (SAM 3's
  // presence token), in [0, 1]; 1 for a segmenter without one.
  float presence = 1.0f;
};

// The seam for text-prompted segmenters (the SAM 3 adapter implements it).
class ObjectSegmenter {
 public:
  virtual ~ObjectSegmenter() = default;
  virtual std::string Describe() const = 0;
  // Every instance of `text` in `image` (RGB, the keyframe's image file).
  virtual Segmentation Segment(const ImageU8& image,
                               const std::string& text) = 0;
};

// The released code's rule: a pixel is on an instance's mask when
// sigmoid(logit) > mask_threshold, and an instance is kept when
// score * presence > keep_threshold.
struct InstanceFilterOptions {
  double mask_threshold = 0.5;
  double keep_threshold = 0.5;

  bool Check(std::string* why) const;
};

struct KeptInstance {
  int index = -1;  // in Segmentation::instances
  float score = 0.0f;
  float presence = 0.0f;
  ImageF mask;  // 0 or 1, image size
};

// The kept instances, their masks resized bilinearly (align_corners=False)
// to width x height and thresholded.
std::vector<KeptInstance> KeepInstances(const Segmentation& segmentation,
                                        int width,
                                        int height,
                                        const InstanceFilterOptions& options);

struct DetectOptions {
  // A reconstruct output folder (with its cache and cache/keyframes.json).
  std::filesystem::path input_path;
  std::string text;  // what to look for, passed to the segmenter
  // Image names of the keyframes to search (e.g. query's best ones).
  std::vector<std::string> keyframes;
  BoxMethod box = BoxMethod::kMinVolume;  // --box
  InstanceFilterOptions instances;
  OutlierOptions outliers;
  // Detections from different keyframes overlapping at least this much are
  // one object (MergeDetections), in (0, 1].
  double merge_overlap = 0.5;  // --merge_overlap
  // detections.json; empty: INPUT/semantic/detections.json. The PLY and PNG
  // go beside it with the extensions .ply and .png.
  std::filesystem::path output_path;

  bool Check(std::string* why) const;
};

struct Detection {
  std::string image_name;  // the keyframe
  int keyframe_index = -1;
  int instance = -1;  // index in the segmenter's output
  float score = 0.0f;
  float presence = 0.0f;
  OrientedBox box;
  int num_mask_pixels = 0;              // grid pixels under the mask
  int num_lifted = 0;                   // of those, confident
  int num_outliers = 0;                 // dropped by the outlier rule
  std::vector<Eigen::Vector3d> points;  // kept, world frame (box fitted to)
  std::vector<std::array<uint8_t, 3>> colors;
  int object = -1;  // index in DetectResult::objects
};

// One object seen in one or more keyframes.
struct DetectedObject {
  std::vector<int> detections;  // indices of its detections, best first
  float score = 0.0f;           // its best detection's score x presence
  OrientedBox box;              // fitted to all its detections' points
  int num_points = 0;
};

// DetectOptions::merge_overlap's rule (in (0, 1]), for the options structs
// that carry it: false with the reason in *why otherwise.
bool CheckMergeOverlap(double merge_overlap, std::string* why);

// Merges detections of the same object made in different keyframes, greedily
// and best first (score x presence, then input order). A detection joins the
// object it overlaps most when the overlap is at least `min_overlap` and the
// object has no detection from the same keyframe yet (the segmenter already
// told that image's instances apart); otherwise it starts an object. The
// overlap is the larger of the share of the detection's points inside the
// object's box and the share of the object's points inside the detection's
// box (within 1 % of that box's largest extent, as thin boxes of flat
// objects need), so that a partial view of an object still joins it. Each
// object's box is refitted with `method` to the points of all its
// detections. Sets each detection's `object`; objects come in the order they
// were started.
std::vector<DetectedObject> MergeDetections(std::vector<Detection>* detections,
                                            BoxMethod method,
                                            double min_overlap);

struct DetectResult {
  std::string text;
  std::string segmenter;  // its Describe()
  BoxMethod box = BoxMethod::kMinVolume;
  std::vector<Detection> detections;    // in keyframe, then instance order
  std::vector<DetectedObject> objects;  // MergeDetections of the detections
  // Kept instances with fewer than 4 confident points (or a degenerate
  // set), one line each; they get no box.
  std::vector<std::string> skipped;
  std::filesystem::path json_path;
  std::filesystem::path ply_path;
  std::filesystem::path overlay_path;
  double segment_s = 0.0;
  double lift_s = 0.0;
  double box_s = 0.0;
};

// Segments each keyframe, lifts, filters and fits the kept instances, merges
// them into objects, and writes the three outputs atomically. The PLY holds
// each object's points (from every keyframe, in their image colours) and its
// box in the object's colour; the overlay tints each mask in its object's
// colour. No kept instance is a result (an empty list), not an error. Throws
// InputError (one line) for bad options or a reconstruction without keyframe
// depth.
DetectResult RunDetect(const DetectOptions& options,
                       ObjectSegmenter& segmenter);

// The detections.json RunDetect writes.
std::string DetectResultJson(const DetectResult& result);

}  // namespace vggt_slam
