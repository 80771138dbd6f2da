#include "vggt_slam/pipeline/reconstruct.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <sstream>

#include "frame_source.h"
#include "keyframe_store.h"
#include "loop_closer.h"
#include "vggt_slam/backend/reconstruction.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/io/video.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/pipeline/keyframe_embeddings.h"
#include "vggt_slam/pipeline/report.h"
#include "vggt_slam/pipeline/salad_descriptor_extractor.h"
#include "vggt_slam/pipeline/submap_assembler.h"
#include "vggt_slam/pipeline/vggt_submap_predictor.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/process.h"
#include "vggt_slam/util/progress.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

// Images smaller than this on a side are skipped: optical flow (21 px
// windows, 3 pyramid levels) and the network's 14 px patches need more.
constexpr int kMinImageSidePx = 32;

// The frames of regular submap k that it adds: all but the overlap frame.
int FirstNewFrame(int submap_index) { return submap_index == 0 ? 0 : 1; }

// The run, top to bottom: list the images, start or resume the cache,
// replay the cached submaps, then per input image decode, select keyframes,
// and per submap predict, add to the graph, close loops and cache; finally
// export and report.
class Pipeline {
 public:
  Pipeline(const ReconstructOptions& options,
           SubmapPredictor& predictor,
           DescriptorExtractor* extractor,
           const std::string& retrieval_note,
           const RunProvenance& provenance)
      : options_(options),
        predictor_(predictor),
        extractor_(extractor),
        graph_(options.backend),
        assembler_(options.submap_size),
        cache_dir_(options.output_path / "cache"),
        loop_closer_(options,
                     predictor,
                     graph_,
                     keyframes_,
                     cache_dir_,
                     &result_.timings) {
    result_.predictor = predictor.Describe();
    result_.retrieval =
        extractor != nullptr ? extractor->Describe() : retrieval_note;
    result_.provenance = provenance;
    if (extractor != nullptr) {
      // Re-ranking scores lc_rerank_topk candidates per loop kept.
      RetrievalOptions retrieval = options.retrieval;
      retrieval.max_loops *= options.lc_rerank_topk;
      database_ = std::make_unique<DescriptorDatabase>(extractor->dimension(),
                                                       retrieval);
    }
    if (!options.semantic_model_path.empty()) {
      PeCoreOptions pe_core;
      pe_core.model_path = options.semantic_model_path;
      pe_core.model_config = options.semantic_model_config;
      pe_core.device = options.vggt.device;
      pe_core.num_threads = options.vggt.num_threads;
      semantic_ = std::make_unique<KeyframeEmbedder>(pe_core);
      result_.semantic.model = semantic_->Describe();
      result_.semantic.model_id = semantic_->ModelId();
      embeddings_.model_id = semantic_->ModelId();
      embeddings_.config_name = semantic_->ConfigName();
      embeddings_.model_path = fs::absolute(options.semantic_model_path);
      if (!options.semantic_model_config.empty()) {
        embeddings_.model_config = fs::absolute(options.semantic_model_config);
      }
      embeddings_.embeddings.resize(0, semantic_->dimension());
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
  // Appends the record's embeddings (of its new keyframes) to embeddings_.
  void AddEmbeddings(const SubmapRecord& record);
  void Export();
  void WriteEmbeddings();
  std::string StatusLine() const;

  const ReconstructOptions& options_;
  SubmapPredictor& predictor_;
  DescriptorExtractor* extractor_;
  std::unique_ptr<DescriptorDatabase> database_;
  std::unique_ptr<KeyframeEmbedder> semantic_;  // null: no embeddings
  KeyframeEmbeddings embeddings_;
  SubmapGraph graph_;
  SubmapAssembler<KeyframeImage> assembler_;
  std::unique_ptr<FrameSource> source_;
  fs::path cache_dir_;
  KeyframeStore keyframes_;
  ReconstructResult result_;
  LoopCloser loop_closer_;
  std::unique_ptr<ProgressBar> progress_;
};

ReconstructResult Pipeline::Run() {
  const Timer total;
  source_ = OpenFrameSource(options_);
  source_->Summarize(&result_);
  LogInfo("reconstruct: " + source_->Describe());
  LogInfo("reconstruct: predictor " + result_.predictor);
  if (semantic_ != nullptr) {
    LogInfo("reconstruct: keyframe embeddings " + result_.semantic.model);
  }
  if (extractor_ == nullptr) {
    LogInfo("reconstruct: loop closure off (" + result_.retrieval + ")");
  } else {
    LogInfo("reconstruct: retrieval " + result_.retrieval);
  }
  PrepareOutput();

  const int num_cached = options_.resume ? CountCachedSubmaps(cache_dir_) : 0;
  progress_ = std::make_unique<ProgressBar>(
      "reconstruct", static_cast<long long>(source_->num_expected()));
  int first_input = 0;
  if (num_cached > 0) {
    ReplayCache(num_cached);
    // The selector restarts on the last keyframe exactly as it was left
    // there: a fresh selector makes it a keyframe and detects the same
    // corners on it.
    first_input = keyframes_.back().input_index;
  }
  ProcessInput(first_input);
  source_->Summarize(&result_);
  if (!result_.video.warning.empty()) LogWarning(result_.video.warning);
  if (auto last = assembler_.Finish()) ProcessSubmap(std::move(*last));
  progress_->Finish();
  if (keyframes_.size() < 2) {
    const int usable = result_.num_frames_read;
    if (usable < 2) {
      VGGT_SLAM_THROW_INPUT(
          InputPath(options_).string()
          << ": " << usable << " usable image(s) of " << result_.num_images
          << "; at least 2 are needed"
          << (result_.unreadable.empty()
                  ? ""
                  : " (unreadable: " + result_.unreadable.front() + ")"));
    }
    VGGT_SLAM_THROW_INPUT(InputPath(options_).string()
                          << ": the " << usable
                          << " images gave 1 keyframe (the camera does not "
                             "move by --min_disparity "
                          << options_.keyframes.min_disparity_px
                          << " px); at least 2 keyframes are needed: lower "
                             "--min_disparity");
  }
  Export();
  if (semantic_ != nullptr) WriteEmbeddings();
  result_.num_keyframes = keyframes_.size();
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
  const nlohmann::json fingerprint =
      RunFingerprint(options_,
                     source_->FingerprintNames(),
                     result_.provenance.model_files,
                     result_.predictor,
                     result_.retrieval,
                     result_.semantic.model_id);
  if (options_.resume && HasRunManifest(cache_dir_)) {
    CheckRunManifest(cache_dir_, fingerprint, options_.output_path);
    CreateWritableDirectory(cache_dir_);
    LogInfo("reconstruct: resuming the run in " +
            options_.output_path.string());
    return;
  }
  CheckExportFolder(options_.output_path, options_.exports.overwrite);
  std::error_code error;
  fs::remove_all(cache_dir_, error);
  if (error) {
    VGGT_SLAM_THROW_INPUT("cannot remove the old cache "
                          << cache_dir_.string() << ": " << error.message());
  }
  // Embeddings of an earlier run in this folder would not match this one.
  fs::remove(KeyframeEmbeddingsPath(options_.output_path), error);
  CreateWritableDirectory(cache_dir_);
  WriteRunManifest(cache_dir_, fingerprint);
}

void Pipeline::ReplayCache(int num_cached) {
  for (int k = 0; k < num_cached; ++k) {
    const Timer cache_timer;
    const fs::path path = SubmapCachePath(cache_dir_, k);
    SubmapRecord record = ReadSubmapRecord(path);
    result_.timings.cache_s += cache_timer.ElapsedSeconds();
    const std::vector<FramePrediction>& frames = record.prediction.frames;
    const int overlap_keyframe = keyframes_.size() - 1;
    if (record.prediction.submap_index != k || frames.size() < 2 ||
        (k > 0 && frames[0].keyframe_index != overlap_keyframe)) {
      VGGT_SLAM_THROW_INPUT("cache file " << path.string()
                                          << " does not continue the cached "
                                             "submaps before it; start over "
                                             "with --overwrite 1");
    }
    for (size_t f = (k == 0 ? 0 : 1); f < frames.size(); ++f) {
      const CachedFrameInfo& info = record.frame_info[f];
      const std::optional<InputImage> image =
          source_->CachedFrame(info.input_index, frames[f]);
      if (!image || frames[f].keyframe_index != keyframes_.size()) {
        VGGT_SLAM_THROW_INPUT(
            "cache file " << path.string() << " was made from other images ("
                          << frames[f].image_name
                          << "); start over with --overwrite 1");
      }
      keyframes_.Add({info.input_index,
                      image->name,
                      image->path,
                      image->timestamp_s,
                      info.original_width,
                      info.original_height});
    }
    SubmapSummary summary;
    summary.from_cache = true;
    summary.fallbacks = record.fallbacks;
    summary.predictor_s = record.preprocess_s + record.network_s;
    summary.cache_bytes = FileSizeOrZero(path);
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
  source_->Start(first_input);
  SourceFrame input;
  // Grey for tracking; colour is decoded for keyframes only.
  for (Timer timer; source_->Next(&input); timer.Restart()) {
    const int i = input.input_index;
    const ImageU8& image = input.gray;
    if (input.error.empty() &&
        (image.width < kMinImageSidePx || image.height < kMinImageSidePx)) {
      std::ostringstream error;
      error << "image " << input.path.string() << " is " << image.width << "x"
            << image.height << " px; at least " << kMinImageSidePx
            << " px per side are needed";
      input.error = error.str();
    }
    if (!input.error.empty()) {
      if (!keyframes_.empty() && i == keyframes_.back().input_index) {
        VGGT_SLAM_THROW_INPUT("cannot resume: the last cached keyframe "
                              << input.path.string()
                              << " is unreadable now: " << input.error);
      }
      result_.timings.image_reading_s += timer.ElapsedSeconds();
      LogWarning("skipping " + input.path.string() + ": " + input.error);
      result_.unreadable.push_back(input.path.string() + ": " + input.error);
      progress_->Update(i + 1, StatusLine());
      continue;
    }
    result_.timings.image_reading_s += timer.ElapsedSeconds();
    timer.Restart();
    const bool resumed_keyframe =
        !keyframes_.empty() && i == keyframes_.back().input_index;
    if (!resumed_keyframe) ++result_.num_frames_read;
    const cv::Mat gray(image.height,
                       image.width,
                       CV_8UC1,
                       const_cast<uint8_t*>(image.pixels.data()));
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
      timer.Restart();
      // A video frame's image file is written here.
      const fs::path path = source_->ImageFile();
      result_.timings.image_reading_s += timer.ElapsedSeconds();
      // A resumed run restarts on its last cached keyframe: the overlap
      // frame of the next submap, already in keyframes_.
      if (!resumed_keyframe) {
        keyframes_.Add({i,
                        input.name,
                        path,
                        input.timestamp_s,
                        image.width,
                        image.height});
        LogVerbose("reconstruct: keyframe " +
                   std::to_string(keyframes_.size() - 1) + " = " + input.name +
                   " (" + decision.reason + ", " +
                   std::to_string(decision.num_tracked) + " corners, " +
                   FormatFixed(decision.mean_disparity_px, 1) + " px)");
      }
      KeyframeImage keyframe;
      keyframe.keyframe_index = keyframes_.size() - 1;
      keyframe.input_index = i;
      keyframe.image_name = input.name;
      keyframe.path = path;
      keyframe.timestamp_s = input.timestamp_s;
      timer.Restart();
      keyframe.image = source_->Colour();
      result_.timings.image_reading_s += timer.ElapsedSeconds();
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

void Pipeline::ProcessSubmap(std::vector<KeyframeImage> frames) {
  const int k = static_cast<int>(result_.submaps.size());
  std::vector<const KeyframeImage*> pointers;
  for (const KeyframeImage& frame : frames) pointers.push_back(&frame);
  SubmapRecord record;
  PredictorTiming timing;
  record.prediction = predictor_.PredictSubmap(pointers, k, false, &timing);
  FinalizePrediction(
      options_, keyframes_, pointers, &record.prediction, &record.fallbacks);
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
  if (semantic_ != nullptr) {
    const Timer timer;
    record.semantic_embeddings =
        semantic_->Embed({pointers.begin() + FirstNewFrame(k), pointers.end()});
    record.semantic_s = timer.ElapsedSeconds();
  }
  result_.timings.semantic_s += record.semantic_s;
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
  result_.submaps.back().cache_bytes = FileSizeOrZero(path);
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
  keyframes_.AddSubmap(keyframe_indices);
  if (semantic_ != nullptr) AddEmbeddings(*record);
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
      loop_closer_.Verify(candidates, *live, record, summary);
    } else {
      loop_closer_.Replay(*record, summary);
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

  LogInfo(SubmapLogLine(*summary, record->loops, database_ != nullptr));
}

void Pipeline::AddEmbeddings(const SubmapRecord& record) {
  const int k = record.prediction.submap_index;
  const std::vector<FramePrediction>& frames = record.prediction.frames;
  const int first = FirstNewFrame(k);
  const DescriptorMatrix& rows = record.semantic_embeddings;
  if (rows.rows() != static_cast<int>(frames.size()) - first ||
      rows.cols() != embeddings_.embeddings.cols()) {
    VGGT_SLAM_THROW_INPUT(
        "cache file " << SubmapCachePath(cache_dir_, k).string() << " has "
                      << rows.rows() << "x" << rows.cols()
                      << " keyframe embeddings for " << frames.size() - first
                      << " new keyframes of " << embeddings_.embeddings.cols()
                      << " dimensions; delete it to recompute that "
                         "submap, or start over with --overwrite 1");
  }
  DescriptorMatrix& all = embeddings_.embeddings;
  const Eigen::Index before = all.rows();
  all.conservativeResize(before + rows.rows(), Eigen::NoChange);
  all.bottomRows(rows.rows()) = rows;
  for (int f = first; f < static_cast<int>(frames.size()); ++f) {
    const KeyframeInfo& info = keyframes_.at(frames[f].keyframe_index);
    embeddings_.keyframes.push_back(
        {frames[f].keyframe_index, info.name, fs::absolute(info.path), k, f});
  }
}

void Pipeline::WriteEmbeddings() {
  const Timer timer;
  result_.semantic.path = KeyframeEmbeddingsPath(options_.output_path);
  result_.semantic.num_embeddings =
      static_cast<int>(embeddings_.keyframes.size());
  WriteKeyframeEmbeddings(result_.semantic.path, embeddings_);
  result_.timings.semantic_s += timer.ElapsedSeconds();
  LogInfo("reconstruct: wrote " + result_.semantic.path.string() + " (" +
          std::to_string(result_.semantic.num_embeddings) +
          " keyframe embeddings)");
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
    out.depth = DepthInRecoveredCamera(
        graph_.WorldFromNode(camera.node_id), frame, camera.world_from_cam);
    out.confidence = frame.confidence;
    out.confidence_threshold = node.confidence_threshold;
    // Colours of the network grid, from the image file (the cache has none).
    ImageU8 grid = PreprocessImageU8(ReadImage(info.path));
    if (grid.width == frame.width() && grid.height == frame.height()) {
      out.rgb = std::move(grid.pixels);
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
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION_NAMED(image_path.empty() != video_path.empty(),
                               "--image_path or --video_path",
                               image_path.empty() ? "neither" : "both",
                               "exactly one given");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      video_path.empty() || input.image_stride == 1,
      "--image_stride",
      input.image_stride,
      "1 with --video_path (its stride is --video_fps_stride)");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !video_path.empty() || input.video_fps_stride == 1,
      "--video_fps_stride",
      input.video_fps_stride,
      "1 without --video_path");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !output_path.empty(), "--output_path", "nothing", "given");
  // Its rules name the flags already.
  if (!input.Check(why)) return false;
  VGGT_SLAM_CHECK_NESTED_OPTIONS(keyframes);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(backend);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(retrieval);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(exports);
  VGGT_SLAM_CHECK_OPTION_NAMED(
      submap_size >= 1, "--submap_size", submap_size, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      match_threshold >= 0.0 && std::isfinite(match_threshold),
      "--match_threshold",
      match_threshold,
      "a finite number >= 0");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      match_layer >= 0, "--match_layer", match_layer, ">= 0");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      lc_rerank_topk >= 1, "--lc_rerank_topk", lc_rerank_topk, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      camera_model != CameraModel::kKnown ||
          (intrinsics[0] > 0.0 && intrinsics[1] > 0.0),
      "--intrinsics",
      "none",
      "fx,fy,cx,cy with fx, fy > 0 for --camera_model known");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      semantic_model_config.empty() || !semantic_model_path.empty(),
      "--semantic_model_config",
      semantic_model_config.string(),
      "given only with --semantic_model_path");
  if (predictor == PredictorKind::kSim) VGGT_SLAM_CHECK_NESTED_OPTIONS(sim);
  return true;
}

ReconstructResult RunReconstruction(const ReconstructOptions& options,
                                    SubmapPredictor& predictor,
                                    DescriptorExtractor* extractor,
                                    const std::string& retrieval_note,
                                    const RunProvenance& provenance) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  Pipeline pipeline(options, predictor, extractor, retrieval_note, provenance);
  return pipeline.Run();
}

ReconstructResult Reconstruct(const ReconstructOptions& options,
                              const RecordedModels* recorded) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  // Cheap input checks first, so that a bad folder or video fails before a
  // network loads for minutes.
  if (!options.video_path.empty()) {
    // Throws unless the video opens and its first frame decodes.
    const VideoReader video(options.video_path);
  } else if (const ImageInputList input =
                 ListInputImages(options.image_path, options.input);
             input.images.size() < 2) {
    VGGT_SLAM_THROW_INPUT(options.image_path.string()
                          << ": " << input.images.size() << " image(s) ("
                          << input.images.front().path.string()
                          << "); at least 2 are needed");
  }
  if (!options.resume || !HasRunManifest(options.output_path / "cache")) {
    CheckExportFolder(options.output_path, options.exports.overwrite);
  }
  RunProvenance provenance;
  const auto check_models = [&] {
    if (recorded != nullptr) {
      CheckSameModelFiles(
          provenance.model_files, recorded->files, recorded->source);
    }
  };
  const auto add_model = [&](const char* role, const fs::path& path) {
    if (!path.empty()) {
      provenance.model_files.push_back(DescribeModelFile(role, path));
    }
  };
  add_model("semantic_config", options.semantic_model_config);
  add_model("semantic_weights", options.semantic_model_path);
  if (options.predictor == PredictorKind::kSim) {
    check_models();
    SimSubmapPredictor predictor(options.sim);
    SimDescriptorExtractor truth(predictor);
    return RunReconstruction(options, predictor, &truth, "", provenance);
  }
  // The small files first, so that a changed one fails before the network
  // loads.
  add_model("vggt_config", options.vggt.model_config);
  add_model("salad_weights", options.retrieval_model_path);
  add_model("salad_config", options.retrieval_model_config);
  MatchScoreOptions match;
  match.formula = options.match_formula;
  VggtSubmapPredictor predictor(options.vggt, options.match_layer, match);
  add_model("vggt_weights", predictor.weights_path());
  check_models();
  provenance.resolved = predictor.ResolvedSettings();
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
                           "no --retrieval_model_path (SALAD) given",
                           provenance);
}

}  // namespace vggt_slam
