#include "vggt_slam/pipeline/reconstruct.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>

#include "vggt_slam/backend/reconstruction.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/io/network_grid.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/pipeline/report.h"
#include "vggt_slam/pipeline/salad_descriptor_extractor.h"
#include "vggt_slam/pipeline/submap_assembler.h"
#include "vggt_slam/pipeline/vggt_submap_predictor.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/progress.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

// Loop-closure submaps are numbered from here, apart from regular submaps.
constexpr int kLoopSubmapBase = 1 << 24;
// Images smaller than this on a side are skipped: optical flow (21 px
// windows, 3 pyramid levels) and the network's 14 px patches need more.
constexpr int kMinImageSidePx = 32;
constexpr const char* kRunManifest = "run.json";

// What the run keeps of every keyframe (no pixels).
struct KeyframeInfo {
  int input_index = -1;
  std::string name;
  fs::path path;
  double timestamp_s = 0.0;
  int width = 0;
  int height = 0;
};

// Grey 8-bit image for optical flow, alpha composited onto white first.
cv::Mat GrayImage(const ImageU8& image) {
  const ImageU8 rgb = ToRgbOnWhite(image);
  const cv::Mat view(
      rgb.height, rgb.width, CV_8UC3, const_cast<uint8_t*>(rgb.pixels.data()));
  cv::Mat gray;
  cv::cvtColor(view, gray, cv::COLOR_RGB2GRAY);
  return gray;
}

uint64_t Fnv1a(const std::string& text, uint64_t hash) {
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

size_t FileSize(const fs::path& path) {
  std::error_code error;
  const auto size = fs::file_size(path, error);
  return error ? 0 : static_cast<size_t>(size);
}

size_t PeakRssBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (StartsWith(line, "VmHWM:")) {
      const std::vector<std::string_view> fields = SplitFields(line);
      if (fields.size() >= 2) {
        if (const auto kb = ParseInt(fields[1])) {
          return static_cast<size_t>(*kb) * 1024;
        }
      }
    }
  }
  return 0;
}

std::string Fixed(double value, int digits) {
  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(digits);
  text << value;
  return text.str();
}

std::string Scientific(double value) {
  std::ostringstream text;
  text.setf(std::ios::scientific);
  text.precision(2);
  text << value;
  return text.str();
}

// Everything that changes the result: a resumed run must match it exactly.
json RunFingerprint(const ReconstructOptions& options,
                    const ImageInputList& input,
                    const std::string& predictor,
                    const std::string& retrieval) {
  uint64_t hash = 1469598103934665603ull;
  for (const InputImage& image : input.images) {
    hash = Fnv1a(image.name + "\n", hash);
  }
  const KeyframeSelectorOptions& keyframes = options.keyframes;
  const BackendOptions& backend = options.backend;
  return {{"images", {{"count", input.images.size()}, {"names_fnv1a", hash}}},
          {"image_stride", options.input.image_stride},
          {"max_image_count", options.input.max_image_count},
          {"min_disparity", keyframes.min_disparity_px},
          {"keyframes",
           {keyframes.max_corners,
            keyframes.corner_quality,
            keyframes.corner_min_distance_px,
            keyframes.corner_block_size,
            keyframes.lk_window_px,
            keyframes.lk_max_level,
            keyframes.lk_max_iterations,
            keyframes.lk_epsilon,
            keyframes.min_tracked_corners}},
          {"submap_size", options.submap_size},
          {"alignment", AlignmentMethodName(backend.alignment.method)},
          {"conf_threshold", backend.conf_threshold_percent},
          {"sigma", backend.sigma},
          {"lc_threshold", options.retrieval.lc_threshold},
          {"max_loops", options.retrieval.max_loops},
          {"match_threshold", options.match_threshold},
          {"match_layer", options.match_layer},
          {"match_formula", MatchFormulaName(options.match_formula)},
          {"lc_rerank_topk", options.lc_rerank_topk},
          {"salad_input", SaladInputName(options.salad_input)},
          {"camera_model", CameraModelName(options.camera_model)},
          {"intrinsics", options.intrinsics},
          {"predictor", predictor},
          {"retrieval", retrieval},
          {"retrieval_model_path", options.retrieval_model_path.string()}};
}

// The first key whose value differs, for the resume error.
std::string FirstDifference(const json& cached, const json& now) {
  for (auto it = now.begin(); it != now.end(); ++it) {
    if (!cached.contains(it.key()) || cached.at(it.key()) != it.value()) {
      return it.key() + " (cached run: " +
             (cached.contains(it.key()) ? cached.at(it.key()).dump() : "none") +
             ", now: " + it.value().dump() + ")";
    }
  }
  return "";
}

class Pipeline {
 public:
  Pipeline(const ReconstructOptions& options,
           SubmapPredictor& predictor,
           DescriptorExtractor* extractor,
           const std::string& retrieval_note)
      : options_(options),
        predictor_(predictor),
        extractor_(extractor),
        graph_(options.backend),
        assembler_(options.submap_size) {
    result_.predictor = predictor.Describe();
    result_.retrieval =
        extractor != nullptr ? extractor->Describe() : retrieval_note;
    if (extractor != nullptr) {
      // Re-ranking scores lc_rerank_topk candidates per loop kept.
      RetrievalOptions retrieval = options.retrieval;
      retrieval.max_loops *= options.lc_rerank_topk;
      database_ = std::make_unique<DescriptorDatabase>(extractor->dimension(),
                                                       retrieval);
    }
  }

  ReconstructResult Run();

 private:
  void PrepareOutput();
  void ReplayCache(int num_cached);
  void ProcessInput(int first_input);
  void ProcessSubmap(std::vector<KeyframeImage> frames);
  // The graph, retrieval and loop-closure part shared by computed and
  // replayed submaps; `live` holds the images when computing.
  void AddToGraph(SubmapRecord* record,
                  const std::vector<KeyframeImage>* live,
                  SubmapSummary* summary);
  // A retrieval candidate with its loop pair predicted and scored.
  struct ScoredCandidate {
    LoopAttempt attempt;
    LoopPairPrediction pair;
    KeyframeImage retrieved;
  };
  // Verifies the candidates (METHOD.md §5): each is scored in the pass that
  // predicts its loop pair; with lc_rerank_topk 1 each one passing
  // match_threshold is added, otherwise the best max_loops of them by alpha.
  void VerifyLoops(const std::vector<LoopCandidate>& candidates,
                   const std::vector<KeyframeImage>& live,
                   SubmapRecord* record,
                   SubmapSummary* summary);
  ScoredCandidate ScoreCandidate(const LoopCandidate& candidate,
                                 const std::vector<KeyframeImage>& live,
                                 SubmapRecord* record);
  // Adds a scored candidate that passed the threshold to the graph.
  void AcceptLoop(ScoredCandidate* scored,
                  const std::vector<KeyframeImage>& live,
                  SubmapRecord* record,
                  SubmapSummary* summary);
  int NextLoopIndex(const SubmapRecord& record) const;
  void AddLoop(const SubmapPrediction& loop_submap,
               const LoopAttempt& attempt,
               const SubmapPrediction& query_submap,
               SubmapSummary* summary);
  // Network-ready copy of a prediction: repaired, known K, rounded.
  void Finalize(SubmapPrediction* prediction,
                const std::vector<const KeyframeImage*>& frames,
                std::vector<std::string>* fallbacks) const;
  KeyframeImage LoadKeyframe(int keyframe_index) const;
  void Export();
  std::string StatusLine() const;

  const ReconstructOptions& options_;
  SubmapPredictor& predictor_;
  DescriptorExtractor* extractor_;
  std::unique_ptr<DescriptorDatabase> database_;
  SubmapGraph graph_;
  SubmapAssembler<KeyframeImage> assembler_;
  ImageInputList input_;
  fs::path cache_dir_;
  std::vector<KeyframeInfo> keyframes_;
  // Keyframe indices of the frames of every regular submap.
  std::vector<std::vector<int>> submap_keyframes_;
  ReconstructResult result_;
  std::unique_ptr<ProgressBar> progress_;
};

ReconstructResult Pipeline::Run() {
  const Timer total;
  input_ = ListInputImages(options_.image_path, options_.input);
  result_.num_listed = input_.num_listed;
  result_.num_images = static_cast<int>(input_.images.size());
  result_.num_non_images = input_.num_non_images;
  LogInfo("reconstruct: " + std::to_string(input_.images.size()) +
          " images in " + options_.image_path.string() +
          (input_.from_rgb_txt ? " (rgb.txt)" : "") +
          (input_.num_non_images > 0
               ? ", " + std::to_string(input_.num_non_images) +
                     " other files skipped"
               : ""));
  LogInfo("reconstruct: predictor " + result_.predictor);
  if (extractor_ == nullptr) {
    LogInfo("reconstruct: loop closure off (" + result_.retrieval + ")");
  } else {
    LogInfo("reconstruct: retrieval " + result_.retrieval);
  }
  PrepareOutput();

  int num_cached = 0;
  if (options_.resume) {
    while (fs::exists(SubmapCachePath(cache_dir_, num_cached))) ++num_cached;
  }
  progress_ = std::make_unique<ProgressBar>(
      "reconstruct", static_cast<long long>(input_.images.size()));
  int first_input = 0;
  if (num_cached > 0) {
    ReplayCache(num_cached);
    // The selector restarts on the last keyframe exactly as it was left
    // there: a fresh selector makes it a keyframe and detects the same
    // corners on it.
    first_input = keyframes_.back().input_index;
  }
  ProcessInput(first_input);
  if (auto last = assembler_.Finish()) ProcessSubmap(std::move(*last));
  progress_->Finish();
  if (keyframes_.size() < 2) {
    const int usable = result_.num_frames_read;
    if (usable < 2) {
      VGGT_SLAM_THROW_INPUT(
          options_.image_path.string()
          << ": " << usable << " usable image(s) of " << input_.images.size()
          << "; at least 2 are needed"
          << (result_.unreadable.empty()
                  ? ""
                  : " (unreadable: " + result_.unreadable.front() + ")"));
    }
    VGGT_SLAM_THROW_INPUT(options_.image_path.string()
                          << ": the " << usable
                          << " images gave 1 keyframe (the camera does not "
                             "move by --min_disparity "
                          << options_.keyframes.min_disparity_px
                          << " px); at least 2 keyframes are needed: lower "
                             "--min_disparity");
  }
  Export();
  result_.num_keyframes = static_cast<int>(keyframes_.size());
  result_.num_nodes = graph_.num_nodes();
  result_.num_edges = graph_.num_edges();
  result_.final_cost = graph_.TotalCost();
  for (const SubmapSummary& submap : result_.submaps) {
    result_.cache_bytes += submap.cache_bytes;
  }
  result_.peak_rss_bytes = PeakRssBytes();
  result_.peak_cuda_bytes = PeakCudaMemoryBytes();
  result_.timings.total_s = total.ElapsedSeconds();
  WriteReconstructReport(
      options_.output_path / "report.json", options_, result_);
  return result_;
}

void Pipeline::PrepareOutput() {
  const fs::path& output = options_.output_path;
  cache_dir_ = output / "cache";
  const json fingerprint =
      RunFingerprint(options_, input_, result_.predictor, result_.retrieval);
  const fs::path manifest = cache_dir_ / kRunManifest;
  if (options_.resume && fs::is_regular_file(manifest)) {
    const std::vector<std::string> lines = ReadLines(manifest);
    std::string text;
    for (const std::string& line : lines) text += line + "\n";
    const json cached = json::parse(text, nullptr, false);
    if (cached.is_discarded() || !cached.contains("fingerprint")) {
      VGGT_SLAM_THROW_INPUT("cannot resume: " << manifest.string()
                                              << " is unreadable; start over "
                                                 "with --overwrite 1");
    }
    const std::string difference =
        FirstDifference(cached.at("fingerprint"), fingerprint);
    if (!difference.empty()) {
      VGGT_SLAM_THROW_INPUT("cannot resume the run in "
                            << output.string() << ": " << difference
                            << " differs; use the same options, or start "
                               "over with --overwrite 1");
    }
    CreateWritableDirectory(cache_dir_);
    LogInfo("reconstruct: resuming the run in " + output.string());
    return;
  }
  CheckExportFolder(output, options_.exports.overwrite);
  std::error_code error;
  fs::remove_all(cache_dir_, error);
  if (error) {
    VGGT_SLAM_THROW_INPUT("cannot remove the old cache "
                          << cache_dir_.string() << ": " << error.message());
  }
  CreateWritableDirectory(cache_dir_);
  const json run = {{"format", "vggt-slam-run/1"},
                    {"fingerprint", fingerprint}};
  WriteFileAtomically(manifest,
                      [&](std::ostream& out) { out << run.dump(2) << "\n"; });
}

void Pipeline::ReplayCache(int num_cached) {
  for (int k = 0; k < num_cached; ++k) {
    const Timer cache_timer;
    const fs::path path = SubmapCachePath(cache_dir_, k);
    SubmapRecord record = ReadSubmapRecord(path);
    result_.timings.cache_s += cache_timer.ElapsedSeconds();
    const std::vector<FramePrediction>& frames = record.prediction.frames;
    const int overlap_keyframe = static_cast<int>(keyframes_.size()) - 1;
    if (record.prediction.submap_index != k || frames.size() < 2 ||
        (k > 0 && frames[0].keyframe_index != overlap_keyframe)) {
      VGGT_SLAM_THROW_INPUT("cache file " << path.string()
                                          << " does not continue the cached "
                                             "submaps before it; start over "
                                             "with --overwrite 1");
    }
    for (size_t f = (k == 0 ? 0 : 1); f < frames.size(); ++f) {
      const CachedFrameInfo& info = record.frame_info[f];
      if (info.input_index < 0 ||
          info.input_index >= static_cast<int>(input_.images.size()) ||
          input_.images[info.input_index].name != frames[f].image_name ||
          frames[f].keyframe_index != static_cast<int>(keyframes_.size())) {
        VGGT_SLAM_THROW_INPUT(
            "cache file " << path.string() << " was made from other images ("
                          << frames[f].image_name
                          << "); start over with --overwrite 1");
      }
      const InputImage& image = input_.images[info.input_index];
      keyframes_.push_back({info.input_index,
                            image.name,
                            image.path,
                            image.timestamp_s,
                            info.original_width,
                            info.original_height});
    }
    SubmapSummary summary;
    summary.from_cache = true;
    summary.fallbacks = record.fallbacks;
    summary.predictor_s = record.preprocess_s + record.network_s;
    summary.cache_bytes = FileSize(path);
    AddToGraph(&record, nullptr, &summary);
    ++result_.num_resumed_submaps;
  }
  LogInfo("reconstruct: resumed " + std::to_string(num_cached) + " submaps (" +
          std::to_string(keyframes_.size()) + " keyframes) from " +
          cache_dir_.string());
}

void Pipeline::ProcessInput(int first_input) {
  std::unique_ptr<KeyframeSelector> selector;
  int keyframe_width = 0;
  int keyframe_height = 0;
  for (int i = first_input; i < static_cast<int>(input_.images.size()); ++i) {
    const InputImage& input = input_.images[i];
    Timer timer;
    ImageU8 image;
    try {
      image = ReadImage(input.path);
      if (image.width < kMinImageSidePx || image.height < kMinImageSidePx) {
        VGGT_SLAM_THROW_INPUT("image " << input.path.string() << " is "
                                       << image.width << "x" << image.height
                                       << " px; at least " << kMinImageSidePx
                                       << " px per side are needed");
      }
    } catch (const InputError& error) {
      if (!keyframes_.empty() && i == keyframes_.back().input_index) {
        VGGT_SLAM_THROW_INPUT("cannot resume: the last cached keyframe "
                              << input.path.string()
                              << " is unreadable now: " << error.what());
      }
      result_.timings.image_reading_s += timer.ElapsedSeconds();
      LogWarning("skipping " + input.path.string() + ": " + error.what());
      result_.unreadable.push_back(input.path.string() + ": " + error.what());
      progress_->Update(i + 1, StatusLine());
      continue;
    }
    result_.timings.image_reading_s += timer.ElapsedSeconds();
    timer.Restart();
    const bool resumed_keyframe =
        !keyframes_.empty() && i == keyframes_.back().input_index;
    if (!resumed_keyframe) ++result_.num_frames_read;
    const cv::Mat gray = GrayImage(image);
    // A change of image size cannot be tracked: it starts a new keyframe.
    if (selector == nullptr || image.width != keyframe_width ||
        image.height != keyframe_height) {
      if (selector != nullptr) {
        LogVerbose("reconstruct: " + input.name +
                   " changes the image size; it becomes a keyframe");
      }
      selector = std::make_unique<KeyframeSelector>(options_.keyframes);
    }
    const KeyframeDecision decision = selector->Process(gray);
    result_.timings.keyframe_selection_s += timer.ElapsedSeconds();
    if (decision.is_keyframe) {
      keyframe_width = image.width;
      keyframe_height = image.height;
    }
    if (decision.is_keyframe) {
      // A resumed run restarts on its last cached keyframe: the overlap
      // frame of the next submap, already in keyframes_.
      if (!resumed_keyframe) {
        keyframes_.push_back({i,
                              input.name,
                              input.path,
                              input.timestamp_s,
                              image.width,
                              image.height});
        LogVerbose("reconstruct: keyframe " +
                   std::to_string(keyframes_.size() - 1) + " = " + input.name +
                   " (" + decision.reason + ", " +
                   std::to_string(decision.num_tracked) + " corners, " +
                   Fixed(decision.mean_disparity_px, 1) + " px)");
      }
      KeyframeImage keyframe;
      keyframe.keyframe_index = static_cast<int>(keyframes_.size()) - 1;
      keyframe.input_index = i;
      keyframe.image_name = input.name;
      keyframe.path = input.path;
      keyframe.timestamp_s = input.timestamp_s;
      keyframe.image = std::move(image);
      if (auto submap = assembler_.Add(std::move(keyframe))) {
        ProcessSubmap(std::move(*submap));
      }
    }
    progress_->Update(i + 1, StatusLine());
  }
}

std::string Pipeline::StatusLine() const {
  return std::to_string(keyframes_.size()) + " keyframes, " +
         std::to_string(result_.submaps.size()) + " submaps, " +
         std::to_string(result_.num_loops_accepted) + " loops";
}

KeyframeImage Pipeline::LoadKeyframe(int keyframe_index) const {
  const KeyframeInfo& info = keyframes_.at(keyframe_index);
  KeyframeImage keyframe;
  keyframe.keyframe_index = keyframe_index;
  keyframe.input_index = info.input_index;
  keyframe.image_name = info.name;
  keyframe.path = info.path;
  keyframe.timestamp_s = info.timestamp_s;
  keyframe.image = ReadImage(info.path);
  return keyframe;
}

void Pipeline::Finalize(SubmapPrediction* prediction,
                        const std::vector<const KeyframeImage*>& frames,
                        std::vector<std::string>* fallbacks) const {
  if (prediction->frames.size() != frames.size()) {
    VGGT_SLAM_THROW_INPUT("predictor returned " << prediction->frames.size()
                                                << " frames for "
                                                << frames.size());
  }
  RepairPrediction(prediction, fallbacks);
  if (options_.camera_model == CameraModel::kKnown) {
    for (size_t f = 0; f < frames.size(); ++f) {
      FramePrediction& frame = prediction->frames[f];
      const KeyframeInfo& info = keyframes_.at(frames[f]->keyframe_index);
      frame.intrinsics = KnownIntrinsicsOnGrid(options_.intrinsics,
                                               info.width,
                                               info.height,
                                               frame.width(),
                                               frame.height());
    }
  }
  ReduceForCache(prediction);
}

void Pipeline::ProcessSubmap(std::vector<KeyframeImage> frames) {
  const int k = static_cast<int>(result_.submaps.size());
  std::vector<const KeyframeImage*> pointers;
  for (const KeyframeImage& frame : frames) pointers.push_back(&frame);
  SubmapRecord record;
  PredictorTiming timing;
  record.prediction = predictor_.PredictSubmap(pointers, k, false, &timing);
  Finalize(&record.prediction, pointers, &record.fallbacks);
  record.preprocess_s = timing.preprocess_s;
  record.network_s = timing.network_s;
  for (const KeyframeImage& frame : frames) {
    const KeyframeInfo& info = keyframes_.at(frame.keyframe_index);
    record.frame_info.push_back({info.input_index, info.width, info.height});
  }
  if (extractor_ != nullptr) {
    const Timer timer;
    record.descriptors = extractor_->Extract(pointers);
    record.retrieval_s = timer.ElapsedSeconds();
  }
  result_.timings.preprocessing_s += timing.preprocess_s;
  result_.timings.network_s += timing.network_s;
  result_.timings.retrieval_s += record.retrieval_s;
  SubmapSummary summary;
  summary.fallbacks = record.fallbacks;
  summary.predictor_s = timing.preprocess_s + timing.network_s;
  for (const std::string& fallback : record.fallbacks) {
    LogWarning("submap " + std::to_string(k) + ": " + fallback);
  }
  AddToGraph(&record, &frames, &summary);
  const Timer cache_timer;
  const fs::path path = SubmapCachePath(cache_dir_, k);
  WriteSubmapRecord(path, record);
  result_.timings.cache_s += cache_timer.ElapsedSeconds();
  result_.submaps.back().cache_bytes = FileSize(path);
}

void Pipeline::AddToGraph(SubmapRecord* record,
                          const std::vector<KeyframeImage>* live,
                          SubmapSummary* summary) {
  const SubmapPrediction& prediction = record->prediction;
  const int k = prediction.submap_index;
  std::vector<int> keyframe_indices;
  for (const FramePrediction& frame : prediction.frames) {
    keyframe_indices.push_back(frame.keyframe_index);
  }
  submap_keyframes_.push_back(keyframe_indices);
  summary->submap_index = k;
  summary->first_keyframe = keyframe_indices.front();
  summary->last_keyframe = keyframe_indices.back();
  summary->num_frames = static_cast<int>(keyframe_indices.size());

  Timer timer;
  const SubmapUpdate update = graph_.AddSubmap(prediction);
  result_.timings.optimisation_s += timer.ElapsedSeconds();
  summary->solve = update.solve;
  summary->confidence_threshold =
      graph_.node(update.new_nodes.front()).confidence_threshold;
  for (int edge_id : update.new_edges) {
    const GraphEdge& edge = graph_.edge(edge_id);
    if (edge.kind == EdgeKind::kInter) {
      summary->scale = edge.alignment.scale;
      summary->scale_pixels = OverlapPixelsName(edge.alignment.pixels);
      summary->scale_num_pixels = edge.alignment.num_pixels;
    }
  }

  if (database_ != nullptr) {
    timer.Restart();
    if (live != nullptr) {
      const std::vector<LoopCandidate> candidates =
          database_->FindLoopCandidates(k, record->descriptors);
      result_.timings.retrieval_s += timer.ElapsedSeconds();
      VerifyLoops(candidates, *live, record, summary);
    } else {
      size_t next_loop = 0;
      for (const LoopAttempt& attempt : record->loops) {
        if (attempt.accepted) {
          AddLoop(record->loop_submaps.at(next_loop++),
                  attempt,
                  prediction,
                  summary);
        }
      }
    }
    timer.Restart();
    database_->AddSubmap(k, record->descriptors);
    result_.timings.retrieval_s += timer.ElapsedSeconds();
  }
  for (const LoopAttempt& attempt : record->loops) {
    result_.loops.push_back(attempt);
    if (attempt.accepted) ++result_.num_loops_accepted;
  }
  result_.submaps.push_back(*summary);
  result_.num_submaps = static_cast<int>(result_.submaps.size());

  std::ostringstream line;
  line << "submap " << k << (summary->from_cache ? " (cached)" : "")
       << ": keyframes " << summary->first_keyframe << "-"
       << summary->last_keyframe << " (" << summary->num_frames
       << " frames), scale ";
  if (k == 0) {
    line << "- (first)";
  } else {
    line << Fixed(summary->scale, 4) << " [" << summary->scale_pixels << ", "
         << summary->scale_num_pixels << " px]";
  }
  line << ", conf > " << Fixed(summary->confidence_threshold, 3) << ", LM "
       << (update.solve.solved
               ? std::to_string(update.solve.iterations) + " it, cost " +
                     Scientific(update.solve.initial_cost) + " -> " +
                     Scientific(update.solve.final_cost)
               : std::string("skipped"));
  if (database_ == nullptr) {
    line << ", no retrieval";
  } else if (record->loops.empty()) {
    line << ", no loop candidate";
  }
  size_t next_solve = 0;
  for (const LoopAttempt& loop : record->loops) {
    line << "; loop kf " << loop.query_keyframe << " -> kf "
         << loop.retrieved_keyframe << " (submap " << loop.retrieved_submap
         << ", d " << Fixed(loop.distance, 3) << ") alpha "
         << Fixed(loop.alpha, 3) << ": " << loop.outcome;
    if (loop.accepted && next_solve < summary->loop_solves.size()) {
      const SolveSummary& solve = summary->loop_solves[next_solve++];
      line << " (LM " << solve.iterations << " it, cost "
           << Scientific(solve.initial_cost) << " -> "
           << Scientific(solve.final_cost) << ")";
    }
  }
  LogInfo(line.str());
}

int Pipeline::NextLoopIndex(const SubmapRecord& record) const {
  return kLoopSubmapBase + result_.num_loops_accepted +
         static_cast<int>(record.loop_submaps.size());
}

Pipeline::ScoredCandidate Pipeline::ScoreCandidate(
    const LoopCandidate& candidate,
    const std::vector<KeyframeImage>& live,
    SubmapRecord* record) {
  const int k = record->prediction.submap_index;
  const KeyframeImage& query = live.at(candidate.query_frame);
  const int retrieved_keyframe =
      submap_keyframes_.at(candidate.submap_index).at(candidate.frame_index);
  ScoredCandidate scored;
  LoopAttempt& attempt = scored.attempt;
  attempt.query_submap = k;
  attempt.query_frame = candidate.query_frame;
  attempt.query_keyframe = query.keyframe_index;
  attempt.query_image = query.image_name;
  attempt.retrieved_submap = candidate.submap_index;
  attempt.retrieved_frame = candidate.frame_index;
  attempt.retrieved_keyframe = retrieved_keyframe;
  attempt.retrieved_image = keyframes_.at(retrieved_keyframe).name;
  attempt.distance = candidate.distance;
  Timer timer;
  scored.retrieved = LoadKeyframe(retrieved_keyframe);
  result_.timings.image_reading_s += timer.ElapsedSeconds();
  timer.Restart();
  // One network pass gives the pair's prediction and its score; the index is
  // the one the loop gets when it is the next accepted.
  PredictorTiming timing;
  scored.pair = predictor_.PredictLoopPair(
      query, scored.retrieved, NextLoopIndex(*record), &timing);
  attempt.alpha = scored.pair.alpha;
  if (!std::isfinite(attempt.alpha)) attempt.alpha = 0.0;
  if (attempt.alpha < options_.match_threshold) {
    attempt.outcome = "rejected: alpha below --match_threshold " +
                      Fixed(options_.match_threshold, 3);
  }
  const double seconds = timer.ElapsedSeconds();
  record->verification_s += seconds;
  result_.timings.verification_s += seconds;
  return scored;
}

void Pipeline::AcceptLoop(ScoredCandidate* scored,
                          const std::vector<KeyframeImage>& live,
                          SubmapRecord* record,
                          SubmapSummary* summary) {
  const Timer timer;
  const int k = record->prediction.submap_index;
  LoopAttempt& attempt = scored->attempt;
  const KeyframeImage& query = live.at(attempt.query_frame);
  SubmapPrediction& loop_submap = scored->pair.submap;
  const int loop_index = NextLoopIndex(*record);
  loop_submap.submap_index = loop_index;
  loop_submap.is_loop_closure = true;
  std::vector<std::string> fallbacks;
  Finalize(&loop_submap, {&query, &scored->retrieved}, &fallbacks);
  for (const std::string& fallback : fallbacks) {
    record->fallbacks.push_back("loop pair: " + fallback);
    LogWarning("submap " + std::to_string(k) + ", loop pair: " + fallback);
  }
  attempt.loop_submap_index = loop_index;
  try {
    AddLoop(loop_submap, attempt, record->prediction, summary);
    attempt.accepted = true;
    attempt.outcome = "accepted";
    record->loop_submaps.push_back(std::move(loop_submap));
  } catch (const InputError& error) {
    // The graph validates before it changes anything, so a refused loop
    // leaves no trace.
    attempt.loop_submap_index = -1;
    attempt.outcome = std::string("rejected by the back end: ") + error.what();
  }
  const double seconds = timer.ElapsedSeconds();
  record->verification_s += seconds;
  result_.timings.verification_s += seconds;
}

void Pipeline::VerifyLoops(const std::vector<LoopCandidate>& candidates,
                           const std::vector<KeyframeImage>& live,
                           SubmapRecord* record,
                           SubmapSummary* summary) {
  if (options_.lc_rerank_topk == 1) {
    // Each candidate on its own, in retrieval order.
    for (const LoopCandidate& candidate : candidates) {
      ScoredCandidate scored = ScoreCandidate(candidate, live, record);
      if (scored.attempt.outcome.empty()) {
        AcceptLoop(&scored, live, record, summary);
      }
      record->loops.push_back(std::move(scored.attempt));
    }
  } else {
    // Re-ranking (paper §IV-C): all candidates scored, the best max_loops by
    // alpha among those passing the threshold kept (ties: retrieval order),
    // added in retrieval order.
    std::vector<ScoredCandidate> scored;
    for (const LoopCandidate& candidate : candidates) {
      scored.push_back(ScoreCandidate(candidate, live, record));
    }
    std::vector<size_t> passing;
    for (size_t i = 0; i < scored.size(); ++i) {
      if (scored[i].attempt.outcome.empty()) passing.push_back(i);
    }
    std::stable_sort(passing.begin(), passing.end(), [&](size_t a, size_t b) {
      return scored[a].attempt.alpha > scored[b].attempt.alpha;
    });
    const size_t keep = std::min(
        passing.size(), static_cast<size_t>(options_.retrieval.max_loops));
    std::vector<bool> chosen(scored.size(), false);
    for (size_t r = 0; r < keep; ++r) chosen[passing[r]] = true;
    for (size_t i = 0; i < scored.size(); ++i) {
      if (chosen[i]) {
        AcceptLoop(&scored[i], live, record, summary);
      } else if (scored[i].attempt.outcome.empty()) {
        scored[i].attempt.outcome =
            "rejected: re-ranked below the best " +
            std::to_string(options_.retrieval.max_loops) + " of " +
            std::to_string(scored.size()) + " candidates by alpha";
      }
      record->loops.push_back(std::move(scored[i].attempt));
    }
  }
}

void Pipeline::AddLoop(const SubmapPrediction& loop_submap,
                       const LoopAttempt& attempt,
                       const SubmapPrediction& query_submap,
                       SubmapSummary* summary) {
  Timer timer;
  const FramePrediction retrieved =
      ReadCachedFrame(SubmapCachePath(cache_dir_, attempt.retrieved_submap),
                      attempt.retrieved_frame);
  result_.timings.cache_s += timer.ElapsedSeconds();
  timer.Restart();
  const LoopLink query_link{
      graph_.NodeOf(query_submap.submap_index, attempt.query_frame),
      &query_submap.frames.at(attempt.query_frame)};
  const LoopLink retrieved_link{
      graph_.NodeOf(attempt.retrieved_submap, attempt.retrieved_frame),
      &retrieved};
  const SubmapUpdate update =
      graph_.AddLoopClosureSubmap(loop_submap, query_link, retrieved_link);
  result_.timings.optimisation_s += timer.ElapsedSeconds();
  summary->loop_solves.push_back(update.solve);
}

void Pipeline::Export() {
  const Timer timer;
  const std::vector<KeyframeCamera> cameras = KeyframeTrajectory(graph_);
  ExportInput input;
  for (const KeyframeCamera& camera : cameras) {
    const GraphNode& node = graph_.node(camera.node_id);
    const KeyframeInfo& info = keyframes_.at(camera.keyframe_index);
    const FramePrediction frame = ReadCachedFrame(
        SubmapCachePath(cache_dir_, node.submap_index), node.frame_index);
    ExportFrame out;
    out.image_name = info.name;
    out.timestamp_s = info.timestamp_s;
    out.original_width = info.width;
    out.original_height = info.height;
    out.world_from_cam = camera.world_from_cam;
    // Known intrinsics stay fixed in the output cameras (docs/pipeline.md).
    out.intrinsics = options_.camera_model == CameraModel::kKnown
                         ? frame.intrinsics
                         : camera.intrinsics;
    // Depth along the recovered camera's axis of the reconstructed point
    // X_w = H [D K^-1 (u, v, 1); 1] (METHOD.md §6), so the export's points
    // are the back end's.
    const Eigen::Matrix4d world_from_node =
        graph_.WorldFromNode(camera.node_id);
    const Rigid3d cam_from_world = camera.world_from_cam.inverse();
    const Eigen::Matrix3d k_inverse = frame.intrinsics.inverse();
    out.depth.resize(frame.height(), frame.width());
    for (int v = 0; v < frame.height(); ++v) {
      for (int u = 0; u < frame.width(); ++u) {
        const double d = frame.depth(v, u);
        float depth = 0.0f;
        if (d > 0.0) {
          const Eigen::Vector4d point =
              world_from_node *
              (d * (k_inverse * Eigen::Vector3d(u, v, 1.0))).homogeneous();
          if (std::abs(point.w()) > 1e-12) {
            const double z = (cam_from_world * point.hnormalized()).z();
            if (std::isfinite(z) && z > 0.0) depth = static_cast<float>(z);
          }
        }
        out.depth(v, u) = depth;
      }
    }
    out.confidence = frame.confidence;
    out.confidence_threshold = node.confidence_threshold;
    // Colours of the network grid, from the image file (the cache has none).
    const ImageBatch grid = PreprocessImage(ReadImage(info.path));
    if (grid.width == frame.width() && grid.height == frame.height()) {
      const size_t plane = static_cast<size_t>(grid.width) * grid.height;
      out.rgb.resize(plane * 3);
      for (size_t p = 0; p < plane; ++p) {
        for (int c = 0; c < 3; ++c) {
          out.rgb[p * 3 + c] = static_cast<uint8_t>(std::lround(
              std::clamp(grid.pixels[c * plane + p], 0.0f, 1.0f) * 255.0f));
        }
      }
    }
    input.frames.push_back(std::move(out));
  }
  ExportOptions exports = options_.exports;
  // The folder was checked (or is being resumed) and holds the cache now.
  exports.overwrite = true;
  result_.exports = vggt_slam::Export(input, exports, options_.output_path);
  result_.timings.export_s += timer.ElapsedSeconds();
  LogInfo("reconstruct: wrote " + result_.exports.sparse_path.string() + " (" +
          std::to_string(result_.exports.num_images) + " images, " +
          std::to_string(result_.exports.num_points3D) + " points), " +
          result_.exports.dense_ply_path.string() + " (" +
          std::to_string(result_.exports.num_dense_points) + " points), " +
          result_.exports.trajectory_path.string());
}

}  // namespace

CameraModel ParseCameraModel(const std::string& name) {
  if (name == "auto") return CameraModel::kAuto;
  if (name == "known") return CameraModel::kKnown;
  VGGT_SLAM_THROW_INPUT("--camera_model: unknown value '"
                        << name << "'; valid: auto, known");
}

const char* CameraModelName(CameraModel model) {
  return model == CameraModel::kKnown ? "known" : "auto";
}

std::array<double, 4> ParseIntrinsics(const std::string& text) {
  const std::vector<std::string> fields = Split(text, ',');
  std::array<double, 4> values{};
  bool ok = fields.size() == 4;
  for (size_t i = 0; ok && i < 4; ++i) {
    const std::optional<double> value = ParseDouble(Trim(fields[i]));
    ok = value.has_value() && std::isfinite(*value);
    if (ok) values[i] = *value;
  }
  if (!ok || !(values[0] > 0.0) || !(values[1] > 0.0)) {
    VGGT_SLAM_THROW_INPUT(
        "--intrinsics: expected fx,fy,cx,cy (four numbers, "
        "fx and fy > 0, pixels of the original images), "
        "got '"
        << text << "'");
  }
  return values;
}

PredictorKind ParsePredictorKind(const std::string& name) {
  if (name == "vggt") return PredictorKind::kVggt;
  if (name == "sim") return PredictorKind::kSim;
  VGGT_SLAM_THROW_INPUT("--predictor: unknown value '"
                        << name << "'; valid: vggt, sim");
}

const char* PredictorKindName(PredictorKind kind) {
  return kind == PredictorKind::kSim ? "sim" : "vggt";
}

bool ReconstructOptions::Check(std::string* why) const {
  std::ostringstream problem;
  std::string inner;
  if (image_path.empty()) {
    problem << "--image_path is required";
  } else if (output_path.empty()) {
    problem << "--output_path is required";
  } else if (!input.Check(&inner) || !keyframes.Check(&inner) ||
             !backend.Check(&inner) || !retrieval.Check(&inner) ||
             !exports.Check(&inner)) {
    problem << inner;
  } else if (submap_size < 1) {
    problem << "--submap_size must be >= 1, got " << submap_size;
  } else if (!(match_threshold >= 0.0) || !std::isfinite(match_threshold)) {
    problem << "--match_threshold must be a number >= 0, got "
            << match_threshold;
  } else if (match_layer < 0) {
    problem << "--match_layer must be >= 0, got " << match_layer;
  } else if (lc_rerank_topk < 1) {
    problem << "--lc_rerank_topk must be >= 1, got " << lc_rerank_topk;
  } else if (camera_model == CameraModel::kKnown &&
             !(intrinsics[0] > 0.0 && intrinsics[1] > 0.0)) {
    problem << "--camera_model known needs --intrinsics fx,fy,cx,cy";
  } else if (predictor == PredictorKind::kSim && !sim.Check(&inner)) {
    problem << inner;
  }
  if (why != nullptr) *why = problem.str();
  return problem.str().empty();
}

void RepairPrediction(SubmapPrediction* submap,
                      std::vector<std::string>* fallbacks) {
  int bad_pixels = 0;
  std::vector<int> bad_focal;
  std::vector<int> bad_pose;
  for (size_t f = 0; f < submap->frames.size(); ++f) {
    FramePrediction& frame = submap->frames[f];
    VGGT_SLAM_CHECK(frame.depth.rows() == frame.confidence.rows() &&
                        frame.depth.cols() == frame.confidence.cols() &&
                        frame.depth.size() > 0,
                    "frame " << f << " has mismatched or empty maps");
    for (Eigen::Index i = 0; i < frame.depth.size(); ++i) {
      float& depth = frame.depth.data()[i];
      float& confidence = frame.confidence.data()[i];
      if (!std::isfinite(depth) || !std::isfinite(confidence)) {
        depth = 0.0f;
        confidence = 0.0f;
        ++bad_pixels;
      }
    }
    Eigen::Matrix3d& k = frame.intrinsics;
    for (int axis = 0; axis < 2; ++axis) {
      if (!std::isfinite(k(axis, axis)) || !(k(axis, axis) > 0.0) ||
          !k.allFinite()) {
        bad_focal.push_back(static_cast<int>(f));
        k = Eigen::Matrix3d::Identity();
        k(0, 0) = k(1, 1) = frame.width();
        k(0, 2) = frame.width() / 2.0;
        k(1, 2) = frame.height() / 2.0;
        break;
      }
    }
    if (!frame.cam_from_world.matrix().allFinite()) {
      bad_pose.push_back(static_cast<int>(f));
      frame.cam_from_world =
          f == 0 ? Rigid3d::Identity() : submap->frames[f - 1].cam_from_world;
    }
  }
  const auto frame_list = [](const std::vector<int>& frames) {
    std::string text;
    for (int f : frames) text += (text.empty() ? "" : ",") + std::to_string(f);
    return text;
  };
  if (bad_pixels > 0) {
    fallbacks->push_back(std::to_string(bad_pixels) +
                         " pixels with non-finite depth or confidence set to "
                         "depth 0, confidence 0 (unused)");
  }
  if (!bad_focal.empty()) {
    fallbacks->push_back("non-finite or non-positive focal length in frames " +
                         frame_list(bad_focal) + " replaced by the grid width");
  }
  if (!bad_pose.empty()) {
    fallbacks->push_back("non-finite pose in frames " + frame_list(bad_pose) +
                         " replaced by the previous frame's");
  }
}

Eigen::Matrix3d KnownIntrinsicsOnGrid(const std::array<double, 4>& intrinsics,
                                      int original_width,
                                      int original_height,
                                      int grid_width,
                                      int grid_height) {
  const NetworkGridMapping mapping = ComputeNetworkGridMapping(
      original_width, original_height, grid_width, grid_height, "--intrinsics");
  return IntrinsicsOnGrid(mapping, intrinsics);
}

ReconstructResult RunReconstruction(const ReconstructOptions& options,
                                    SubmapPredictor& predictor,
                                    DescriptorExtractor* extractor,
                                    const std::string& retrieval_note) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  Pipeline pipeline(options, predictor, extractor, retrieval_note);
  return pipeline.Run();
}

ReconstructResult Reconstruct(const ReconstructOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  // Cheap input checks first, so that a bad folder fails before a network
  // loads for minutes.
  const ImageInputList input =
      ListInputImages(options.image_path, options.input);
  if (input.images.size() < 2) {
    VGGT_SLAM_THROW_INPUT(options.image_path.string()
                          << ": " << input.images.size() << " image(s) ("
                          << input.images.front().path.string()
                          << "); at least 2 are needed");
  }
  if (!options.resume ||
      !fs::is_regular_file(options.output_path / "cache" / kRunManifest)) {
    CheckExportFolder(options.output_path, options.exports.overwrite);
  }
  if (options.predictor == PredictorKind::kSim) {
    SimSubmapPredictor predictor(options.sim);
    SimDescriptorExtractor truth(predictor);
    return RunReconstruction(options, predictor, &truth, "");
  }
  MatchScoreOptions match;
  match.formula = options.match_formula;
  VggtSubmapPredictor predictor(options.vggt, options.match_layer, match);
  if (options.export_loop_plots) {
    predictor.EnableLoopPlots(options.output_path / "loops",
                              options.match_threshold);
  }
  std::unique_ptr<SaladDescriptorExtractor> salad;
  if (!options.retrieval_model_path.empty()) {
    SaladOptions salad_options;
    salad_options.model_path = options.retrieval_model_path;
    salad_options.model_config = options.retrieval_model_config;
    salad_options.device = options.vggt.device;
    salad_options.num_threads = options.vggt.num_threads;
    salad = std::make_unique<SaladDescriptorExtractor>(salad_options,
                                                       options.salad_input);
  }
  return RunReconstruction(options,
                           predictor,
                           salad.get(),
                           "no --retrieval_model_path (SALAD) given");
}

}  // namespace vggt_slam
