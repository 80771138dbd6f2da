#include "vggt_slam/pipeline/sim_predictor.h"

#include <chrono>
#include <optional>
#include <sstream>
#include <thread>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {

bool SimPredictorOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(
      !dataset_path.empty(), dataset_path, "a dataset folder (not empty)");
  VGGT_SLAM_CHECK_NESTED_OPTIONS(noise);
  VGGT_SLAM_CHECK_OPTION(overlap_stride_px >= 1, overlap_stride_px, ">= 1");
  VGGT_SLAM_CHECK_OPTION(
      descriptor_position_scale_m > 0.0, descriptor_position_scale_m, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      descriptor_axis_scale > 0.0, descriptor_axis_scale, "> 0");
  VGGT_SLAM_CHECK_OPTION(network_s >= 0.0 && network_s <= 3600.0,
                         network_s,
                         "seconds in [0, 3600]");
  VGGT_SLAM_CHECK_OPTION(
      video_frame_step >= 0, video_frame_step, ">= 0 (0: match by file name)");
  return true;
}

SimSubmapPredictor::SimSubmapPredictor(const SimPredictorOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("simulated predictor: " << why);
  }
  sequence_ = std::make_unique<SimSequence>(
      SimSequence::FromDataset(options_.dataset_path, options_.dataset_format));
  SubmapSimulatorOptions simulator;
  // The pipeline chooses keyframes, submaps and loops; the simulator only
  // predicts. With every frame a keyframe and no loop search its constructor
  // reads nothing.
  simulator.keyframe_rule = KeyframeRule::kAll;
  simulator.loops.max_loops_per_submap = 0;
  simulator.loops.overlap_stride_px = options_.overlap_stride_px;
  simulator.noise = options_.noise;
  simulator.seed = options_.seed;
  simulator_ = std::make_unique<SubmapSimulator>(*sequence_, simulator);
  for (size_t i = 0; i < sequence_->size(); ++i) {
    const SimFrame& frame = sequence_->frame(i);
    frame_by_file_name_[frame.image_path.filename().string()] =
        static_cast<int>(i);
  }
}

SimSubmapPredictor::~SimSubmapPredictor() = default;

std::string SimSubmapPredictor::Describe() const {
  std::ostringstream text;
  text << "simulator (" << sequence_->source() << " "
       << options_.dataset_path.string() << ", noise " << options_.noise.preset
       << ", seed " << options_.seed << ")";
  return text.str();
}

int SimSubmapPredictor::SequenceFrame(const KeyframeImage& frame) const {
  if (options_.video_frame_step > 0) {
    const std::optional<double> video_index =
        LastNumberInName(frame.image_name);
    const double index = video_index.value_or(-1.0) * options_.video_frame_step;
    if (index < 0.0 || index >= static_cast<double>(sequence_->size())) {
      VGGT_SLAM_THROW_INPUT("simulated predictor: video frame "
                            << frame.image_name << " times video_frame_step "
                            << options_.video_frame_step
                            << " is not a frame of the dataset "
                            << options_.dataset_path.string() << " ("
                            << sequence_->size() << " frames)");
    }
    return static_cast<int>(index);
  }
  const auto found = frame_by_file_name_.find(frame.path.filename().string());
  if (found == frame_by_file_name_.end()) {
    VGGT_SLAM_THROW_INPUT("simulated predictor: image "
                          << frame.path.string()
                          << " is not a colour frame of the dataset "
                          << options_.dataset_path.string());
  }
  return found->second;
}

SubmapPrediction SimSubmapPredictor::PredictSubmap(
    const std::vector<const KeyframeImage*>& frames,
    int submap_index,
    bool is_loop_closure,
    PredictorTiming* timing) {
  const Timer timer;
  std::vector<int> sequence_frames;
  std::vector<int> keyframes;
  for (const KeyframeImage* frame : frames) {
    sequence_frames.push_back(SequenceFrame(*frame));
    keyframes.push_back(frame->keyframe_index);
  }
  SubmapPrediction prediction =
      simulator_->MakeExternalSubmap(sequence_frames, keyframes, submap_index);
  prediction.is_loop_closure = is_loop_closure;
  // The pass takes network_s in all: the simulation is part of the stand-in,
  // not extra time beside it (it costs ~0.35 s for 17 frames, which a GPU
  // run would not spend).
  const double left = options_.network_s - timer.ElapsedSeconds();
  if (!is_loop_closure && left > 0.0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(left));
  }
  for (size_t f = 0; f < frames.size(); ++f) {
    prediction.frames[f].image_name = frames[f]->image_name;
    prediction.frames[f].timestamp_s = frames[f]->timestamp_s;
  }
  if (timing != nullptr) timing->network_s += timer.ElapsedSeconds();
  return prediction;
}

double SimSubmapPredictor::MatchScore(const KeyframeImage& query,
                                      const KeyframeImage& retrieved,
                                      PredictorTiming* timing) {
  const Timer timer;
  const double alpha = simulator_->ViewOverlapOfFrames(
      SequenceFrame(query), SequenceFrame(retrieved));
  if (timing != nullptr) timing->network_s += timer.ElapsedSeconds();
  return alpha;
}

// The simulator has no network pass to share: the pair is simulated and its
// view overlap computed, as the two separate calls do.
LoopPairPrediction SimSubmapPredictor::PredictLoopPair(
    const KeyframeImage& query,
    const KeyframeImage& retrieved,
    int submap_index,
    PredictorTiming* timing) {
  LoopPairPrediction pair;
  pair.submap = PredictSubmap({&query, &retrieved}, submap_index, true, timing);
  pair.alpha = MatchScore(query, retrieved, timing);
  return pair;
}

SimDescriptorExtractor::SimDescriptorExtractor(
    const SimSubmapPredictor& predictor)
    : predictor_(predictor) {}

std::string SimDescriptorExtractor::Describe() const {
  std::ostringstream text;
  text << "ground-truth camera centre / "
       << predictor_.options().descriptor_position_scale_m
       << " m and optical axis / "
       << predictor_.options().descriptor_axis_scale;
  return text.str();
}

DescriptorMatrix SimDescriptorExtractor::Extract(
    const std::vector<const KeyframeImage*>& frames) {
  DescriptorMatrix descriptors(static_cast<Eigen::Index>(frames.size()),
                               dimension());
  for (size_t f = 0; f < frames.size(); ++f) {
    const Rigid3d& world_from_cam =
        predictor_.sequence()
            .frame(static_cast<size_t>(predictor_.SequenceFrame(*frames[f])))
            .world_from_cam;
    const Eigen::Vector3d centre =
        world_from_cam.translation() /
        predictor_.options().descriptor_position_scale_m;
    const Eigen::Vector3d axis = world_from_cam.linear().col(2) /
                                 predictor_.options().descriptor_axis_scale;
    descriptors.row(static_cast<Eigen::Index>(f))
        << centre.cast<float>().transpose(),
        axis.cast<float>().transpose();
  }
  return descriptors;
}

}  // namespace vggt_slam
