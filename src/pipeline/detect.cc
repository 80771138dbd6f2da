#include "vggt_slam/pipeline/detect.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vggt_slam/geometry/rigid.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/pipeline/object_lifting.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kFormat = "vggt-slam-detections/1";
// A point within this share of a box's largest extent of it counts as inside
// when detections are merged: another view's points of a flat object (a
// poster, a table top) scatter across the thin box of the first view's.
constexpr double kMergeSlack = 0.01;
// Object colours (RGB) of the overlay's masks and the PLY's box corners and
// edges.
const std::array<std::array<uint8_t, 3>, 6> kPalette{{{230, 25, 75},
                                                      {60, 180, 75},
                                                      {0, 130, 200},
                                                      {245, 130, 48},
                                                      {145, 30, 180},
                                                      {70, 240, 240}}};

json Vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The box's centre, rotation (as a matrix and a quaternion), extents and
// volume.
json BoxJson(const OrientedBox& box) {
  json rotation = json::array();
  for (int r = 0; r < 3; ++r) {
    rotation.push_back(
        {box.rotation(r, 0), box.rotation(r, 1), box.rotation(r, 2)});
  }
  const Eigen::Vector4d q = QuaternionXyzwFromRotation(box.rotation);
  return {{"center", Vector(box.center)},
          {"rotation", rotation},
          {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}},
          {"extents", Vector(box.extents)},
          {"volume", box.Volume()}};
}

json DetectionJson(const Detection& d) {
  json out = {{"image_name", d.image_name},
              {"keyframe_index", d.keyframe_index},
              {"instance", d.instance},
              {"object", d.object},
              {"score", d.score},
              {"presence", d.presence}};
  out.update(BoxJson(d.box));
  out.update({{"num_points", d.points.size()},
              {"num_mask_pixels", d.num_mask_pixels},
              {"num_lifted", d.num_lifted},
              {"num_outliers", d.num_outliers}});
  return out;
}

json ObjectJson(const DetectedObject& object,
                const std::vector<Detection>& detections) {
  json names = json::array();
  for (int d : object.detections) names.push_back(detections[d].image_name);
  json out = {{"detections", object.detections},
              {"image_names", names},
              {"score", object.score}};
  out.update(BoxJson(object.box));
  out["num_points"] = object.num_points;
  return out;
}

template <typename T>
void Put(const T& value, std::string* out) {
  const size_t at = out->size();
  out->resize(at + sizeof(T));
  std::memcpy(out->data() + at, &value, sizeof(T));
}

// Binary little-endian PLY: every object's points (those of all its
// detections), then the 8 corners of each object's box as vertices, and the
// boxes' 12 edges as an edge element between those corners (Open3D's
// read_line_set).
void WriteDetectionsPly(const fs::path& path,
                        const std::vector<Detection>& detections,
                        const std::vector<DetectedObject>& objects) {
  size_t num_points = 0;
  for (const DetectedObject& object : objects) num_points += object.num_points;
  const size_t num_vertices = num_points + 8 * objects.size();
  std::string body;
  const auto vertex = [&](const Eigen::Vector3d& xyz,
                          const std::array<uint8_t, 3>& rgb) {
    for (int i = 0; i < 3; ++i) Put(static_cast<float>(xyz[i]), &body);
    for (uint8_t c : rgb) Put(c, &body);
  };
  for (const DetectedObject& object : objects) {
    for (int index : object.detections) {
      const Detection& d = detections[index];
      for (size_t i = 0; i < d.points.size(); ++i)
        vertex(d.points[i], d.colors[i]);
    }
  }
  for (size_t b = 0; b < objects.size(); ++b) {
    for (const Eigen::Vector3d& corner : objects[b].box.Corners()) {
      vertex(corner, kPalette[b % kPalette.size()]);
    }
  }
  for (size_t b = 0; b < objects.size(); ++b) {
    const int32_t first = static_cast<int32_t>(num_points + 8 * b);
    for (const std::array<int, 2>& edge : OrientedBox::Edges()) {
      Put(first + edge[0], &body);
      Put(first + edge[1], &body);
      for (uint8_t c : kPalette[b % kPalette.size()]) Put(c, &body);
    }
  }
  const std::string header =
      "ply\nformat binary_little_endian 1.0\n"
      "comment vggt-slam detections: object points, then 8 box corners per "
      "object\n"
      "element vertex " +
      std::to_string(num_vertices) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element edge " +
      std::to_string(12 * objects.size()) +
      "\nproperty int vertex1\nproperty int vertex2\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "end_header\n";
  WriteFileAtomically(path, [&](std::ostream& out) { out << header << body; });
}

cv::Scalar OverlayColour(int object) {
  const std::array<uint8_t, 3>& rgb = kPalette[object % kPalette.size()];
  return cv::Scalar(rgb[0], rgb[1], rgb[2]);  // the tile is RGB
}

// One keyframe of the overlay: its image with each kept instance's mask
// tinted and outlined, labelled with score x presence, in the colour of its
// object (`object_of`, the index into the objects; grey for an instance
// without a box, -1).
cv::Mat OverlayTile(const ImageU8& image,
                    const std::vector<KeptInstance>& kept,
                    const std::vector<int>& object_of) {
  cv::Mat tile;
  cv::Mat(image.height,
          image.width,
          CV_8UC3,
          const_cast<uint8_t*>(image.pixels.data()))
      .copyTo(tile);
  for (size_t i = 0; i < kept.size(); ++i) {
    const cv::Scalar colour = object_of[i] < 0 ? cv::Scalar(160, 160, 160)
                                               : OverlayColour(object_of[i]);
    cv::Mat mask;
    cv::Mat(kept[i].mask.rows(),
            kept[i].mask.cols(),
            CV_32F,
            const_cast<float*>(kept[i].mask.data()))
        .convertTo(mask, CV_8U, 255.0);
    cv::Mat tinted = tile.clone();
    tinted.setTo(colour, mask);
    cv::addWeighted(tile, 0.5, tinted, 0.5, 0.0, tile);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(
        mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(tile, contours, -1, colour, 2, cv::LINE_AA);
    const cv::Rect bounds = cv::boundingRect(mask);
    const std::string label = "#" + std::to_string(kept[i].index) + " " +
                              FormatFixed(kept[i].score, 2) + " x " +
                              FormatFixed(kept[i].presence, 2);
    // Dark outline first, so the label reads on the tinted mask too.
    for (const auto& [ink, thickness] :
         {std::pair(cv::Scalar(0, 0, 0), 4), std::pair(colour, 1)}) {
      cv::putText(tile,
                  label,
                  cv::Point(bounds.x + 4, std::max(bounds.y + 18, 18)),
                  cv::FONT_HERSHEY_SIMPLEX,
                  0.6,
                  ink,
                  thickness,
                  cv::LINE_AA);
    }
  }
  return tile;
}

// The keyframes' tiles one above the other.
void WriteOverlay(const fs::path& path, const std::vector<cv::Mat>& tiles) {
  int width = 1, height = 0;
  for (const cv::Mat& tile : tiles) {
    width = std::max(width, tile.cols);
    height += tile.rows;
  }
  ImageU8 sheet(width, std::max(height, 1), 3, 255);
  cv::Mat canvas(sheet.height, sheet.width, CV_8UC3, sheet.pixels.data());
  int y = 0;
  for (const cv::Mat& tile : tiles) {
    tile.copyTo(canvas(cv::Rect(0, y, tile.cols, tile.rows)));
    y += tile.rows;
  }
  WriteImage(path, sheet);
}

}  // namespace

bool InstanceFilterOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION(mask_threshold > 0.0 && mask_threshold < 1.0,
                         mask_threshold,
                         "in (0, 1)");
  VGGT_SLAM_CHECK_OPTION(keep_threshold >= 0.0 && keep_threshold < 1.0,
                         keep_threshold,
                         "in [0, 1)");
  return true;
}

bool DetectOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !input_path.empty(), "--input_path", "nothing", "given");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !Trim(text).empty(), "--text", "'" + text + "'", "a non-empty text");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !keyframes.empty(), "keyframes", "none", "at least one keyframe");
  if (!CheckMergeOverlap(merge_overlap, why)) return false;
  VGGT_SLAM_CHECK_NESTED_OPTIONS(instances);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(outliers);
  return true;
}

bool CheckMergeOverlap(double merge_overlap, std::string* why) {
  VGGT_SLAM_CHECK_OPTION_NAMED(merge_overlap > 0.0 && merge_overlap <= 1.0,
                               "--merge_overlap",
                               merge_overlap,
                               "in (0, 1]");
  return true;
}

std::vector<DetectedObject> MergeDetections(std::vector<Detection>* detections,
                                            BoxMethod method,
                                            double min_overlap) {
  std::vector<Detection>& all = *detections;
  const auto rank = [&](int d) { return all[d].score * all[d].presence; };
  std::vector<int> order(all.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return rank(a) > rank(b);
  });
  std::vector<DetectedObject> objects;
  std::vector<std::vector<Eigen::Vector3d>> object_points;
  for (const int d : order) {
    Detection& detection = all[d];
    int best = -1;
    double best_overlap = 0.0;
    for (size_t o = 0; o < objects.size(); ++o) {
      const bool seen_here =
          std::any_of(objects[o].detections.begin(),
                      objects[o].detections.end(),
                      [&](int member) {
                        return all[member].image_name == detection.image_name;
                      });
      if (seen_here) continue;
      const double overlap = std::max(
          FractionInside(objects[o].box,
                         detection.points,
                         kMergeSlack * objects[o].box.extents.maxCoeff()),
          FractionInside(detection.box,
                         object_points[o],
                         kMergeSlack * detection.box.extents.maxCoeff()));
      if (overlap >= min_overlap && overlap > best_overlap) {
        best = static_cast<int>(o);
        best_overlap = overlap;
      }
    }
    if (best < 0) {
      detection.object = static_cast<int>(objects.size());
      DetectedObject object;
      object.detections = {d};
      object.score = rank(d);
      object.box = detection.box;
      object.num_points = static_cast<int>(detection.points.size());
      objects.push_back(std::move(object));
      object_points.push_back(detection.points);
      continue;
    }
    detection.object = best;
    DetectedObject& object = objects[best];
    std::vector<Eigen::Vector3d>& points = object_points[best];
    object.detections.push_back(d);
    points.insert(
        points.end(), detection.points.begin(), detection.points.end());
    object.num_points = static_cast<int>(points.size());
    // The union holds each member's box-worthy set, so it fits too.
    object.box = FitBox(points, method);
  }
  return objects;
}

std::vector<KeptInstance> KeepInstances(const Segmentation& segmentation,
                                        int width,
                                        int height,
                                        const InstanceFilterOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  // sigmoid(x) > t  <=>  x > logit(t)
  const float logit_threshold = static_cast<float>(
      std::log(options.mask_threshold / (1.0 - options.mask_threshold)));
  std::vector<KeptInstance> kept;
  for (size_t i = 0; i < segmentation.instances.size(); ++i) {
    const SegmentedInstance& instance = segmentation.instances[i];
    if (!(instance.score * segmentation.presence > options.keep_threshold)) {
      continue;
    }
    if (instance.mask_logits.size() == 0) {
      VGGT_SLAM_THROW_INPUT("the segmenter's instance "
                            << i << " has an empty mask");
    }
    // cv::resize's bilinear mode samples at half-pixel centres, as torch's
    // interpolate with align_corners=False.
    cv::Mat resized;
    cv::resize(cv::Mat(instance.mask_logits.rows(),
                       instance.mask_logits.cols(),
                       CV_32F,
                       const_cast<float*>(instance.mask_logits.data())),
               resized,
               cv::Size(width, height),
               0,
               0,
               cv::INTER_LINEAR);
    KeptInstance out;
    out.index = static_cast<int>(i);
    out.score = instance.score;
    out.presence = segmentation.presence;
    out.mask =
        (Eigen::Map<const ImageF>(resized.ptr<float>(), height, width).array() >
         logit_threshold)
            .cast<float>();
    kept.push_back(std::move(out));
  }
  return kept;
}

DetectResult RunDetect(const DetectOptions& options,
                       ObjectSegmenter& segmenter) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  DetectResult result;
  result.text = options.text;
  result.segmenter = segmenter.Describe();
  result.box = options.box;
  result.json_path = options.output_path.empty()
                         ? options.input_path / "semantic" / "detections.json"
                         : options.output_path;
  result.ply_path = fs::path(result.json_path).replace_extension(".ply");
  result.overlay_path = fs::path(result.json_path).replace_extension(".png");
  if (result.json_path.has_parent_path()) {
    CreateWritableDirectory(result.json_path.parent_path());
  }

  // Per keyframe, its image and kept instances and, per kept instance, the
  // index of its detection (-1: none), for the overlay after the merge.
  struct SearchedKeyframe {
    ImageU8 image;
    std::vector<KeptInstance> kept;
    std::vector<int> detection_of;
  };
  std::vector<SearchedKeyframe> searched;
  for (const std::string& name : options.keyframes) {
    Timer timer;
    const KeyframeLifter lifter(options.input_path, name);
    result.lift_s += timer.ElapsedSeconds();
    timer.Restart();
    SearchedKeyframe keyframe;
    keyframe.image = lifter.image();
    keyframe.kept =
        KeepInstances(segmenter.Segment(keyframe.image, options.text),
                      keyframe.image.width,
                      keyframe.image.height,
                      options.instances);
    result.segment_s += timer.ElapsedSeconds();
    for (const KeptInstance& instance : keyframe.kept) {
      keyframe.detection_of.push_back(-1);
      timer.Restart();
      const LiftedPoints lifted = lifter.Lift(instance.mask);
      result.lift_s += timer.ElapsedSeconds();
      timer.Restart();
      Detection detection;
      detection.image_name = name;
      detection.keyframe_index = lifter.keyframe().keyframe_index;
      detection.instance = instance.index;
      detection.score = instance.score;
      detection.presence = instance.presence;
      detection.num_mask_pixels = lifted.num_mask_pixels;
      detection.num_lifted = static_cast<int>(lifted.points.size());
      const std::vector<bool> keep =
          InlierMask(lifted.points, options.outliers);
      for (size_t i = 0; i < keep.size(); ++i) {
        if (!keep[i]) continue;
        detection.points.push_back(lifted.points[i]);
        detection.colors.push_back(lifted.colors[i]);
      }
      detection.num_outliers =
          detection.num_lifted - static_cast<int>(detection.points.size());
      try {
        detection.box = FitBox(detection.points, options.box);
      } catch (const InputError& error) {
        result.skipped.push_back(name + " instance " +
                                 std::to_string(instance.index) + ": " +
                                 error.what());
        LogWarning("detect: no box for " + result.skipped.back());
        continue;
      }
      result.box_s += timer.ElapsedSeconds();
      keyframe.detection_of.back() = static_cast<int>(result.detections.size());
      result.detections.push_back(std::move(detection));
    }
    searched.push_back(std::move(keyframe));
  }
  const Timer merge_timer;
  result.objects =
      MergeDetections(&result.detections, options.box, options.merge_overlap);
  result.box_s += merge_timer.ElapsedSeconds();

  std::vector<cv::Mat> tiles;
  for (const SearchedKeyframe& keyframe : searched) {
    std::vector<int> object_of;
    for (int d : keyframe.detection_of) {
      object_of.push_back(d < 0 ? -1 : result.detections[d].object);
    }
    tiles.push_back(OverlayTile(keyframe.image, keyframe.kept, object_of));
  }
  const std::string text_json = DetectResultJson(result);
  WriteFileAtomically(result.json_path,
                      [&](std::ostream& out) { out << text_json; });
  WriteDetectionsPly(result.ply_path, result.detections, result.objects);
  WriteOverlay(result.overlay_path, tiles);
  return result;
}

std::string DetectResultJson(const DetectResult& result) {
  json detections = json::array();
  for (const Detection& d : result.detections) {
    detections.push_back(DetectionJson(d));
  }
  json objects = json::array();
  for (const DetectedObject& object : result.objects) {
    objects.push_back(ObjectJson(object, result.detections));
  }
  const json out = {{"format", kFormat},
                    {"text", result.text},
                    {"segmenter", result.segmenter},
                    {"box", BoxMethodName(result.box)},
                    {"detections", detections},
                    {"objects", objects},
                    {"skipped", result.skipped},
                    {"ply", result.ply_path.string()},
                    {"overlay", result.overlay_path.string()},
                    {"timings",
                     {{"segment_s", result.segment_s},
                      {"lift_s", result.lift_s},
                      {"box_s", result.box_s}}}};
  return out.dump(2) + "\n";
}

}  // namespace vggt_slam
