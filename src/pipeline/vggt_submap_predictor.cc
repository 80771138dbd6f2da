#include "vggt_slam/pipeline/vggt_submap_predictor.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "vggt_slam/pipeline/match_plot.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace {

// A batch of crop-preprocessed frames padded to a common height, and where
// each frame's own grid lies in it.
struct PaddedBatch {
  ImageBatch batch;
  std::vector<int> top_px;     // padding rows above each frame's grid
  std::vector<int> height_px;  // each frame's own grid height
};

PaddedBatch PreprocessFrames(const std::vector<const KeyframeImage*>& frames) {
  std::vector<ImageBatch> singles;
  singles.reserve(frames.size());
  for (const KeyframeImage* frame : frames) {
    try {
      singles.push_back(PreprocessImage(frame->image));
    } catch (const InputError& error) {
      VGGT_SLAM_THROW_INPUT("image " << frame->path.string() << ": "
                                     << error.what());
    }
  }
  PaddedBatch padded;
  ImageBatch& batch = padded.batch;
  batch.num_images = static_cast<int>(singles.size());
  batch.width = singles.front().width;
  for (const ImageBatch& single : singles) {
    VGGT_SLAM_CHECK(single.width == batch.width,
                    "crop preprocessing gave widths " << single.width << " and "
                                                      << batch.width);
    batch.height = std::max(batch.height, single.height);
  }
  // White padding, top and bottom equally (the reference loader's rule).
  batch.pixels.assign(batch.FrameSize() * singles.size(), 1.0f);
  const size_t plane = static_cast<size_t>(batch.height) * batch.width;
  for (size_t f = 0; f < singles.size(); ++f) {
    const ImageBatch& single = singles[f];
    const int top = (batch.height - single.height) / 2;
    padded.top_px.push_back(top);
    padded.height_px.push_back(single.height);
    const size_t single_plane =
        static_cast<size_t>(single.height) * single.width;
    for (int c = 0; c < 3; ++c) {
      std::copy_n(single.pixels.begin() + c * single_plane,
                  single_plane,
                  batch.pixels.begin() + f * batch.FrameSize() + c * plane +
                      static_cast<size_t>(top) * batch.width);
    }
  }
  return padded;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& matrix) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      matrix, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  if ((u * svd.matrixV().transpose()).determinant() < 0.0) u.col(2) *= -1.0;
  return u * svd.matrixV().transpose();
}

// The network's outputs as the pipeline's submap: poses relative to frame 0
// (re-orthonormalised), each frame cropped back to its own grid.
SubmapPrediction ToSubmap(const VggtPrediction& out,
                          const PaddedBatch& padded,
                          const std::vector<const KeyframeImage*>& frames,
                          int submap_index,
                          bool is_loop_closure) {
  SubmapPrediction prediction;
  prediction.submap_index = submap_index;
  prediction.is_loop_closure = is_loop_closure;
  const int width = out.width;
  const size_t plane = static_cast<size_t>(out.height) * width;
  Rigid3d first_from_world = Rigid3d::Identity();
  for (size_t f = 0; f < frames.size(); ++f) {
    FramePrediction frame;
    frame.keyframe_index = frames[f]->keyframe_index;
    frame.image_name = frames[f]->image_name;
    frame.timestamp_s = frames[f]->timestamp_s;
    Eigen::Matrix<double, 3, 4> extrinsic;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c)
        extrinsic(r, c) = out.extrinsic[f * 12 + r * 4 + c];
    }
    Rigid3d cam_from_world = Rigid3d::Identity();
    cam_from_world.linear() = NearestRotation(extrinsic.leftCols<3>());
    cam_from_world.translation() = extrinsic.col(3);
    // METHOD.md §3: frame 0 is the submap's reference, exactly the identity;
    // relative poses (what the intra edges use) are unchanged by this.
    if (f == 0) first_from_world = cam_from_world;
    frame.cam_from_world = cam_from_world * first_from_world.inverse();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        frame.intrinsics(r, c) = out.intrinsic[f * 9 + r * 3 + c];
    }
    const int top = padded.top_px[f];
    const int height = padded.height_px[f];
    frame.intrinsics(1, 2) -= top;
    frame.depth.resize(height, width);
    frame.confidence.resize(height, width);
    const float* depth =
        out.depth.data() + f * plane + static_cast<size_t>(top) * width;
    const float* confidence =
        out.depth_conf.data() + f * plane + static_cast<size_t>(top) * width;
    std::copy_n(depth, static_cast<size_t>(height) * width, frame.depth.data());
    std::copy_n(confidence,
                static_cast<size_t>(height) * width,
                frame.confidence.data());
    prediction.frames.push_back(std::move(frame));
  }
  return prediction;
}

}  // namespace

VggtSubmapPredictor::VggtSubmapPredictor(const VggtOptions& options,
                                         int match_layer,
                                         const MatchScoreOptions& match)
    : predictor_(std::make_unique<VggtPredictor>(options)),
      match_layer_(match_layer),
      match_(match) {
  const int depth = predictor_->config().aggregator.depth;
  if (match_layer < 0 || match_layer >= depth) {
    VGGT_SLAM_THROW_INPUT("--match_layer "
                          << match_layer << " is not a global block of "
                          << predictor_->config().name << " (valid: 0.."
                          << depth - 1 << ")");
  }
}

VggtSubmapPredictor::~VggtSubmapPredictor() = default;

void VggtSubmapPredictor::EnableLoopPlots(const std::filesystem::path& folder,
                                          double match_threshold) {
  loop_plot_folder_ = folder;
  plot_threshold_ = match_threshold;
}

std::string VggtSubmapPredictor::Describe() const {
  std::ostringstream text;
  text << predictor_->config().name << " ("
       << predictor_->weights_path().string() << ", "
       << ComputeDeviceName(predictor_->device()) << ", "
       << PrecisionName(predictor_->precision()) << ")";
  return text.str();
}

const std::filesystem::path& VggtSubmapPredictor::weights_path() const {
  return predictor_->weights_path();
}

std::vector<std::pair<std::string, std::string>>
VggtSubmapPredictor::ResolvedSettings() const {
  const Precision precision = predictor_->precision();
  return {{"vggt.device", ComputeDeviceName(predictor_->device())},
          {"vggt.precision", PrecisionName(precision)},
          {"vggt.heads_precision",
           predictor_->heads_in_compute_precision()
               ? PrecisionName(precision)
               : PrecisionName(Precision::kFp32)},
          {"vggt.model_config", predictor_->config().name}};
}

SubmapPrediction VggtSubmapPredictor::PredictSubmap(
    const std::vector<const KeyframeImage*>& frames,
    int submap_index,
    bool is_loop_closure,
    PredictorTiming* timing) {
  VGGT_SLAM_CHECK(!frames.empty(), "a submap needs frames");
  Timer timer;
  const PaddedBatch padded = PreprocessFrames(frames);
  if (timing != nullptr) timing->preprocess_s += timer.ElapsedSeconds();
  timer.Restart();
  const VggtPrediction out = predictor_->Predict(padded.batch);
  if (timing != nullptr) timing->network_s += timer.ElapsedSeconds();

  timer.Restart();
  SubmapPrediction prediction =
      ToSubmap(out, padded, frames, submap_index, is_loop_closure);
  if (timing != nullptr) timing->preprocess_s += timer.ElapsedSeconds();
  return prediction;
}

double VggtSubmapPredictor::MatchScore(const KeyframeImage& query,
                                       const KeyframeImage& retrieved,
                                       PredictorTiming* timing) {
  Timer timer;
  const PaddedBatch padded = PreprocessFrames({&query, &retrieved});
  if (timing != nullptr) timing->preprocess_s += timer.ElapsedSeconds();
  timer.Restart();
  const double alpha =
      predictor_->Match(padded.batch, match_layer_, match_).score.alpha;
  if (timing != nullptr) timing->network_s += timer.ElapsedSeconds();
  return alpha;
}

LoopPairPrediction VggtSubmapPredictor::PredictLoopPair(
    const KeyframeImage& query,
    const KeyframeImage& retrieved,
    int submap_index,
    PredictorTiming* timing) {
  Timer timer;
  const std::vector<const KeyframeImage*> frames = {&query, &retrieved};
  const PaddedBatch padded = PreprocessFrames(frames);
  if (timing != nullptr) timing->preprocess_s += timer.ElapsedSeconds();
  timer.Restart();
  const VggtPredictor::PairResult out =
      predictor_->PredictPair(padded.batch, match_layer_, match_);
  if (timing != nullptr) timing->network_s += timer.ElapsedSeconds();
  timer.Restart();
  LoopPairPrediction pair;
  pair.submap = ToSubmap(out.prediction, padded, frames, submap_index, true);
  pair.alpha = out.match.score.alpha;
  if (!loop_plot_folder_.empty()) {
    char name[64];
    std::snprintf(name,
                  sizeof(name),
                  "kf%06d_kf%06d.png",
                  query.keyframe_index,
                  retrieved.keyframe_index);
    // Created at the first plot, so that the output folder stays empty until
    // the pipeline has checked it.
    std::error_code error;
    std::filesystem::create_directories(loop_plot_folder_, error);
    if (error) {
      VGGT_SLAM_THROW_INPUT("cannot create the loop plot folder "
                            << loop_plot_folder_.string() << ": "
                            << error.message());
    }
    MatchPlotOptions plot;
    plot.patch_size = predictor_->config().patch_embed.patch_size;
    plot.match_threshold = plot_threshold_;
    WriteMatchPlot(loop_plot_folder_ / name,
                   padded.batch,
                   out.match.score,
                   out.match.qk.patch_start,
                   plot);
  }
  if (timing != nullptr) timing->preprocess_s += timer.ElapsedSeconds();
  return pair;
}

}  // namespace vggt_slam
