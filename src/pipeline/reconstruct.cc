#include "vggt_slam/pipeline/reconstruct.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "bounded_queue.h"
#include "frame_source.h"
#include "keyframe_store.h"
#include "loop_closer.h"
#include "run_plan.h"
#include "vggt_slam/backend/reconstruction.h"
#include "vggt_slam/frontend/keyframes.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/io/video.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/pipeline/keyframe_embeddings.h"
#include "vggt_slam/pipeline/keyframe_geometry.h"
#include "vggt_slam/pipeline/report.h"
#include "vggt_slam/pipeline/salad_descriptor_extractor.h"
#include "vggt_slam/pipeline/stages.h"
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

std::vector<int> KeyframeIndices(const SubmapPrediction& prediction) {
  std::vector<int> indices;
  for (const FramePrediction& frame : prediction.frames) {
    indices.push_back(frame.keyframe_index);
  }
  return indices;
}

// One run of one stage (stages.h). An unstaged run (kAll), top to bottom:
// list the images, start or resume the cache, replay the cached submaps,
// then per input image decode and select keyframes, and per submap predict,
// verify its loop candidates, cache and add to the graph; finally export and
// report. The stages do the same work apart, through the cache.
class Pipeline {
 public:
  Pipeline(const ReconstructOptions& options,
           const StageOptions& stage,
           SubmapPredictor& predictor,
           DescriptorExtractor* extractor,
           const std::string& retrieval_note,
           const RunProvenance& provenance)
      : options_(options),
        stage_(stage),
        predictor_(predictor),
        extractor_(extractor),
        graph_(options.backend),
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
    result_.stage.stage = stage.stage;
    result_.stage.shard = stage.shard;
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
  void ListInput();
  // What the cache's run.json must hold for this run (cache.h).
  nlohmann::json Fingerprint() const;
  // kAll and kPlan: a fresh cache, or (--resume) the one of the same run;
  // true when resuming.
  bool StartCache();
  // The later stages: the cache and plan of a plan stage with the same
  // fingerprint.
  void OpenPlannedCache();
  void UsePlannedInput();
  void StageAll();
  void StagePlan();
  void StagePredict();
  void StageVerify();
  void StageFinish();
  // Refuses a run of fewer than 2 keyframes, saying why.
  void RequireTwoKeyframes() const;
  // Throws InputError unless every submap has its file(s) of `stage`.
  void RequireStageDone(ReconstructStage stage) const;
  // predict and verify: `compute` for every submap of the shard, in order,
  // under the shard's lock; it returns false for a submap found done.
  void RunShard(const std::function<bool(int)>& compute);
  void ReplayCache(int num_cached);
  // What the reading side counts, merged into the result when it ends.
  struct ReadingTally {
    int num_frames_read = 0;
    std::vector<std::string> unreadable;
    double image_reading_s = 0.0;
    double keyframe_selection_s = 0.0;
  };
  // A submap's keyframes with their pixels, and the keyframes first seen in
  // it, handed from the reading side to the network side.
  struct AssembledSubmap {
    std::vector<KeyframeInfo> new_keyframes;
    std::vector<KeyframeImage> frames;
  };
  // `colour` decodes the keyframe's colour pixels when called (on the
  // reading thread, before the next frame is read).
  using KeyframeCallback =
      std::function<void(const KeyframeInfo& info,
                         bool resumed,
                         const std::function<ImageU8()>& colour)>;
  // Decodes grey and selects keyframes from input `first_input` on, calling
  // `on_keyframe` for each (`resumed`: input `resumed_input`, the last cached
  // keyframe, seen again); `num_keyframes` were known before. Touches
  // neither keyframes_ nor result_, so it can run on a thread of its own.
  void SelectKeyframes(int first_input,
                       int resumed_input,
                       int num_keyframes,
                       ReadingTally* tally,
                       const KeyframeCallback& on_keyframe);
  // --prefetch_submaps > 0: `read` on a thread of its own, delivering into a
  // queue of that many submaps, and `compute` on this one; the order of the
  // submaps, and so every result, is that of the sequential run.
  void ReadAhead(const std::function<
                     void(const std::function<void(AssembledSubmap)>&)>& read,
                 const std::function<void(AssembledSubmap)>& compute);
  // kAll: everything of one submap.
  void ComputeSubmap(std::vector<KeyframeImage> frames);
  SubmapRecord PredictSubmap(const std::vector<KeyframeImage>& frames, int k);
  // Verification of submap k against the submaps in database_ (0 .. k-1).
  LoopRecord VerifySubmap(int k,
                          const DescriptorMatrix& descriptors,
                          const std::vector<KeyframeImage>& frames);
  std::vector<KeyframeImage> LoadSubmapFrames(int k);
  // The graph part shared by computed, replayed and finished submaps.
  void AddToGraph(const SubmapRecord& record,
                  const LoopRecord& loops,
                  SubmapSummary* summary);
  // Appends the record's embeddings (of its new keyframes) to embeddings_.
  void AddEmbeddings(const SubmapRecord& record);
  // Export, embeddings and counts after the last submap.
  void Conclude();
  void Export();
  void WriteEmbeddings();
  std::string StatusLine() const;

  const ReconstructOptions& options_;
  const StageOptions& stage_;
  SubmapPredictor& predictor_;
  DescriptorExtractor* extractor_;
  std::unique_ptr<DescriptorDatabase> database_;
  std::unique_ptr<KeyframeEmbedder> semantic_;  // null: no embeddings
  KeyframeEmbeddings embeddings_;
  SubmapGraph graph_;
  std::unique_ptr<FrameSource> source_;
  fs::path cache_dir_;
  KeyframeStore keyframes_;
  RunPlan plan_;  // the later stages
  ReconstructResult result_;
  LoopCloser loop_closer_;
  std::unique_ptr<ProgressBar> progress_;
  // For the progress line, which the reading thread writes.
  std::atomic<int> num_keyframes_seen_{0};
  std::atomic<int> num_submaps_done_{0};
  std::atomic<int> num_loops_done_{0};
};

ReconstructResult Pipeline::Run() {
  const Timer total;
  ListInput();
  switch (stage_.stage) {
    case ReconstructStage::kAll:
      StageAll();
      break;
    case ReconstructStage::kPlan:
      StagePlan();
      break;
    case ReconstructStage::kPredict:
      StagePredict();
      break;
    case ReconstructStage::kVerify:
      StageVerify();
      break;
    case ReconstructStage::kFinish:
      StageFinish();
      break;
  }
  result_.num_keyframes = keyframes_.size();
  result_.num_submaps = static_cast<int>(result_.submaps.size());
  result_.peak_rss_bytes = PeakRssBytes();
  result_.peak_cuda_bytes = PeakCudaMemoryBytes();
  result_.timings.total_s = total.ElapsedSeconds();
  if (stage_.stage == ReconstructStage::kAll ||
      stage_.stage == ReconstructStage::kFinish) {
    WriteReconstructReport(
        options_.output_path / "report.json", options_, result_);
  }
  return result_;
}

void Pipeline::ListInput() {
  source_ = OpenFrameSource(options_);
  source_->Summarize(&result_);
  const std::string stage =
      stage_.stage == ReconstructStage::kAll
          ? ""
          : std::string(" --stage ") + ReconstructStageName(stage_.stage) +
                (stage_.shard.count > 1 ? " --shard " + stage_.shard.Name()
                                        : "");
  LogInfo("reconstruct" + stage + ": " + source_->Describe());
  LogInfo("reconstruct: predictor " + result_.predictor);
  if (semantic_ != nullptr) {
    LogInfo("reconstruct: keyframe embeddings " + result_.semantic.model);
  }
  if (extractor_ == nullptr) {
    LogInfo("reconstruct: loop closure off (" + result_.retrieval + ")");
  } else {
    LogInfo("reconstruct: retrieval " + result_.retrieval);
  }
}

void Pipeline::StageAll() {
  const int num_cached = StartCache() ? CountCachedSubmaps(cache_dir_) : 0;
  progress_ = std::make_unique<ProgressBar>(
      "reconstruct", static_cast<long long>(source_->num_expected()));
  if (num_cached > 0) ReplayCache(num_cached);
  // The reading side (decoding, keyframe selection, the keyframes' colour)
  // runs ahead of the network side; keyframes_ belongs to the network side,
  // so new keyframes travel with the submap they complete.
  const int num_known = keyframes_.size();
  const int resumed_input = num_known > 0 ? keyframes_.back().input_index : -1;
  ReadingTally tally;
  const auto read = [&](const std::function<void(AssembledSubmap)>& deliver) {
    SubmapAssembler<KeyframeImage> assembler(options_.submap_size);
    AssembledSubmap next;
    int index = num_known;
    // The selector restarts on the last cached keyframe exactly as it was
    // left there: a fresh selector makes it a keyframe and detects the same
    // corners on it; it is the overlap frame of the next submap.
    SelectKeyframes(std::max(resumed_input, 0),
                    resumed_input,
                    num_known,
                    &tally,
                    [&](const KeyframeInfo& info,
                        bool resumed,
                        const std::function<ImageU8()>& colour) {
                      KeyframeImage image;
                      image.keyframe_index = resumed ? index - 1 : index++;
                      image.input_index = info.input_index;
                      image.image_name = info.name;
                      image.path = info.path;
                      image.timestamp_s = info.timestamp_s;
                      image.image = colour();
                      if (!resumed) next.new_keyframes.push_back(info);
                      if (auto frames = assembler.Add(std::move(image))) {
                        next.frames = std::move(*frames);
                        deliver(std::move(next));
                        next = {};
                      }
                    });
    if (auto frames = assembler.Finish()) {
      next.frames = std::move(*frames);
      deliver(std::move(next));
    }
  };
  const auto compute = [&](AssembledSubmap submap) {
    for (KeyframeInfo& info : submap.new_keyframes) {
      keyframes_.Add(std::move(info));
    }
    ComputeSubmap(std::move(submap.frames));
  };
  if (options_.prefetch_submaps == 0) {
    read(compute);
  } else {
    ReadAhead(read, compute);
  }
  result_.num_frames_read += tally.num_frames_read;
  result_.unreadable.insert(result_.unreadable.end(),
                            tally.unreadable.begin(),
                            tally.unreadable.end());
  result_.timings.image_reading_s += tally.image_reading_s;
  result_.timings.keyframe_selection_s += tally.keyframe_selection_s;
  source_->Summarize(&result_);
  if (!result_.video.warning.empty()) LogWarning(result_.video.warning);
  progress_->Finish();
  RequireTwoKeyframes();
  Conclude();
}

void Pipeline::ReadAhead(
    const std::function<void(const std::function<void(AssembledSubmap)>&)>&
        read,
    const std::function<void(AssembledSubmap)>& compute) {
  BoundedQueue<AssembledSubmap> queue(options_.prefetch_submaps);
  // Thrown on the reading thread when the network side has stopped.
  struct Stopped {};
  std::exception_ptr reading_error;
  std::thread reader([&] {
    try {
      read([&](AssembledSubmap submap) {
        if (!queue.Push(std::move(submap))) throw Stopped{};
      });
    } catch (const Stopped&) {
    } catch (...) {
      reading_error = std::current_exception();
    }
    queue.Close();
  });
  try {
    for (bool first = true;; first = false) {
      const Timer timer;
      std::optional<AssembledSubmap> submap = queue.Pop();
      const double waited = timer.ElapsedSeconds();
      result_.timings.input_wait_s += waited;
      if (first) result_.timings.first_input_wait_s = waited;
      if (!submap) break;
      compute(std::move(*submap));
    }
  } catch (...) {
    queue.Close();
    reader.join();
    throw;
  }
  reader.join();
  if (reading_error) std::rethrow_exception(reading_error);
}

void Pipeline::StagePlan() {
  if (StartCache() && fs::is_regular_file(RunPlanPath(cache_dir_))) {
    // The fingerprint matched, so the plan is this run's.
    plan_ = ReadRunPlan(RunPlanPath(cache_dir_));
    for (const KeyframeInfo& info : plan_.keyframes) keyframes_.Add(info);
    UsePlannedInput();
    result_.stage.num_cached = static_cast<int>(plan_.submaps.size());
    LogInfo("reconstruct: kept the plan " + RunPlanPath(cache_dir_).string() +
            " (" + std::to_string(plan_.submaps.size()) + " submaps)");
    return;
  }
  progress_ = std::make_unique<ProgressBar>(
      "plan", static_cast<long long>(source_->num_expected()));
  ReadingTally tally;
  SelectKeyframes(
      0,
      -1,
      0,
      &tally,
      [&](const KeyframeInfo& info, bool, const std::function<ImageU8()>&) {
        keyframes_.Add(info);
      });
  source_->Summarize(&result_);
  if (!result_.video.warning.empty()) LogWarning(result_.video.warning);
  result_.num_frames_read = tally.num_frames_read;
  result_.unreadable = tally.unreadable;
  result_.timings.image_reading_s = tally.image_reading_s;
  result_.timings.keyframe_selection_s = tally.keyframe_selection_s;
  progress_->Finish();
  RequireTwoKeyframes();
  for (int i = 0; i < keyframes_.size(); ++i) {
    plan_.keyframes.push_back(keyframes_.at(i));
  }
  plan_.submaps =
      GroupKeyframesIntoSubmaps(keyframes_.size(), options_.submap_size);
  plan_.num_listed = result_.num_listed;
  plan_.num_images = result_.num_images;
  plan_.num_non_images = result_.num_non_images;
  plan_.video = result_.video;
  plan_.num_frames_read = result_.num_frames_read;
  plan_.unreadable = result_.unreadable;
  WriteRunPlan(RunPlanPath(cache_dir_), plan_);
  result_.stage.num_computed = static_cast<int>(plan_.submaps.size());
  LogInfo("reconstruct: planned " + std::to_string(plan_.submaps.size()) +
          " submaps of " + std::to_string(keyframes_.size()) +
          " keyframes in " + RunPlanPath(cache_dir_).string());
}

void Pipeline::StagePredict() {
  OpenPlannedCache();
  RunShard([&](int k) {
    const fs::path path = SubmapCachePath(cache_dir_, k);
    if (options_.resume && fs::exists(path)) return false;
    const SubmapRecord record = PredictSubmap(LoadSubmapFrames(k), k);
    const Timer timer;
    WriteSubmapRecord(path, record);
    result_.timings.cache_s += timer.ElapsedSeconds();
    return true;
  });
}

void Pipeline::StageVerify() {
  OpenPlannedCache();
  RequireStageDone(ReconstructStage::kPredict);
  int num_in_database = 0;
  RunShard([&](int k) {
    const fs::path path = LoopCachePath(cache_dir_, k);
    if (options_.resume && fs::exists(path)) return false;
    LoopRecord loops;
    loops.submap_index = k;
    if (database_ != nullptr) {
      // Candidates come from the submaps before k, as in an unstaged run.
      const Timer timer;
      for (; num_in_database < k; ++num_in_database) {
        database_->AddSubmap(num_in_database,
                             ReadCachedDescriptors(
                                 SubmapCachePath(cache_dir_, num_in_database)));
      }
      const DescriptorMatrix descriptors =
          ReadCachedDescriptors(SubmapCachePath(cache_dir_, k));
      result_.timings.cache_s += timer.ElapsedSeconds();
      loops = VerifySubmap(k, descriptors, LoadSubmapFrames(k));
    }
    const Timer timer;
    WriteLoopRecord(path, loops);
    result_.timings.cache_s += timer.ElapsedSeconds();
    return true;
  });
}

void Pipeline::RunShard(const std::function<bool(int)>& compute) {
  const Shard& shard = stage_.shard;
  const std::string name = std::string(ReconstructStageName(stage_.stage)) +
                           " shard " + shard.Name();
  ClaimShardCount(cache_dir_, stage_.stage, shard);
  const ShardLock lock(
      cache_dir_, stage_.stage, shard, [&](const std::string& holder) {
        LogInfo("reconstruct: " + name + " is being run by another task (" +
                holder + "); waiting for it to end");
      });
  result_.stage.waited_for = lock.waited_for();
  const int num_submaps = static_cast<int>(plan_.submaps.size());
  progress_ = std::make_unique<ProgressBar>(
      ReconstructStageName(stage_.stage),
      (num_submaps - shard.index + shard.count - 1) / shard.count);
  int done = 0;
  for (int k = 0; k < num_submaps; ++k) {
    if (!shard.Owns(k)) continue;
    ++(compute(k) ? result_.stage.num_computed : result_.stage.num_cached);
    progress_->Update(++done, StatusLine());
  }
  progress_->Finish();
}

void Pipeline::StageFinish() {
  OpenPlannedCache();
  RequireStageDone(ReconstructStage::kPredict);
  RequireStageDone(ReconstructStage::kVerify);
  const int num_submaps = static_cast<int>(plan_.submaps.size());
  progress_ = std::make_unique<ProgressBar>("finish", num_submaps);
  for (int k = 0; k < num_submaps; ++k) {
    const Timer timer;
    const fs::path path = SubmapCachePath(cache_dir_, k);
    const SubmapRecord record = ReadSubmapRecord(path);
    const LoopRecord loops = ReadLoopRecord(LoopCachePath(cache_dir_, k));
    result_.timings.cache_s += timer.ElapsedSeconds();
    if (record.prediction.submap_index != k || loops.submap_index != k ||
        KeyframeIndices(record.prediction) != plan_.submaps[k]) {
      VGGT_SLAM_THROW_INPUT("cache file " << path.string()
                                          << " does not match the plan "
                                          << RunPlanPath(cache_dir_).string()
                                          << "; start over with --overwrite 1");
    }
    SubmapSummary summary;
    summary.from_cache = true;
    summary.predictor_s = record.preprocess_s + record.network_s;
    summary.cache_bytes =
        FileSizeOrZero(path) + FileSizeOrZero(LoopCachePath(cache_dir_, k));
    AddToGraph(record, loops, &summary);
    result_.stage.num_cached += 1;
    progress_->Update(k + 1, StatusLine());
  }
  progress_->Finish();
  Conclude();
}

void Pipeline::RequireTwoKeyframes() const {
  if (keyframes_.size() >= 2) return;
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

void Pipeline::RequireStageDone(ReconstructStage stage) const {
  int missing = 0;
  fs::path first_missing;
  for (int k = 0; k < static_cast<int>(plan_.submaps.size()); ++k) {
    const fs::path path = stage == ReconstructStage::kPredict
                              ? SubmapCachePath(cache_dir_, k)
                              : LoopCachePath(cache_dir_, k);
    if (!fs::exists(path)) {
      if (missing++ == 0) first_missing = path;
    }
  }
  if (missing > 0) {
    VGGT_SLAM_THROW_INPUT("--stage "
                          << ReconstructStageName(stage_.stage)
                          << " needs every submap through --stage "
                          << ReconstructStageName(stage) << ": " << missing
                          << " of " << plan_.submaps.size()
                          << " are missing (first: " << first_missing.string()
                          << "); run or finish that stage first");
  }
}

nlohmann::json Pipeline::Fingerprint() const {
  return RunFingerprint(options_,
                        source_->FingerprintNames(),
                        result_.provenance.model_files,
                        result_.predictor,
                        result_.retrieval,
                        result_.semantic.model_id);
}

bool Pipeline::StartCache() {
  const nlohmann::json fingerprint = Fingerprint();
  if (options_.resume && HasRunManifest(cache_dir_)) {
    CheckRunManifest(cache_dir_, fingerprint, options_.output_path);
    CreateWritableDirectory(cache_dir_);
    LogInfo("reconstruct: resuming the run in " +
            options_.output_path.string());
    return true;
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
  return false;
}

void Pipeline::OpenPlannedCache() {
  if (!HasRunManifest(cache_dir_)) {
    VGGT_SLAM_THROW_INPUT("--stage " << ReconstructStageName(stage_.stage)
                                     << ": " << cache_dir_.string()
                                     << " holds no run; run --stage plan "
                                        "first");
  }
  CheckRunManifest(cache_dir_, Fingerprint(), options_.output_path);
  plan_ = ReadRunPlan(RunPlanPath(cache_dir_));
  for (const KeyframeInfo& info : plan_.keyframes) keyframes_.Add(info);
  for (const std::vector<int>& submap : plan_.submaps) {
    keyframes_.AddSubmap(submap);
  }
  UsePlannedInput();
  num_keyframes_seen_ = keyframes_.size();
}

void Pipeline::UsePlannedInput() {
  // What the plan stage read, not what this task's source has read (a
  // video source has read nothing here).
  result_.num_listed = plan_.num_listed;
  result_.num_images = plan_.num_images;
  result_.num_non_images = plan_.num_non_images;
  result_.video = plan_.video;
  result_.num_frames_read = plan_.num_frames_read;
  result_.unreadable = plan_.unreadable;
}

void Pipeline::ReplayCache(int num_cached) {
  for (int k = 0; k < num_cached; ++k) {
    const Timer cache_timer;
    const fs::path path = SubmapCachePath(cache_dir_, k);
    const SubmapRecord record = ReadSubmapRecord(path);
    const LoopRecord loops = ReadLoopRecord(LoopCachePath(cache_dir_, k));
    result_.timings.cache_s += cache_timer.ElapsedSeconds();
    const std::vector<FramePrediction>& frames = record.prediction.frames;
    const int overlap_keyframe = keyframes_.size() - 1;
    if (record.prediction.submap_index != k || loops.submap_index != k ||
        frames.size() < 2 ||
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
    keyframes_.AddSubmap(KeyframeIndices(record.prediction));
    if (database_ != nullptr) database_->AddSubmap(k, record.descriptors);
    SubmapSummary summary;
    summary.from_cache = true;
    summary.predictor_s = record.preprocess_s + record.network_s;
    summary.cache_bytes =
        FileSizeOrZero(path) + FileSizeOrZero(LoopCachePath(cache_dir_, k));
    AddToGraph(record, loops, &summary);
    ++result_.num_resumed_submaps;
  }
  num_keyframes_seen_ = keyframes_.size();
  LogInfo("reconstruct: resumed " + std::to_string(num_cached) + " submaps (" +
          std::to_string(keyframes_.size()) + " keyframes) from " +
          cache_dir_.string());
}

namespace {

// A frame read ahead of the keyframe decisions, decoded and tracked on a
// thread of its own.
struct FrameAhead {
  SourceFrame frame;
  // The keyframe it is tracked against; nullptr: none yet.
  std::shared_ptr<const KeyframeReference> reference;
  // Whether `decision` is the frame's against `reference` (not when the
  // frame does not decode or has another size).
  bool evaluated = false;
  KeyframeDecision decision;
  double decoding_s = 0.0;
  double tracking_s = 0.0;  // every evaluation of the frame
  // Last, so that it is destroyed (waiting for the work) first.
  std::future<void> work;
};

int NumReadingThreads(int option) {
  if (option > 0) return option;
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(cores, 1, 8);
}

cv::Mat GrayView(const ImageU8& gray) {
  return cv::Mat(gray.height,
                 gray.width,
                 CV_8UC1,
                 const_cast<uint8_t*>(gray.pixels.data()));
}

}  // namespace

void Pipeline::SelectKeyframes(int first_input,
                               int resumed_input,
                               int num_keyframes,
                               ReadingTally* tally,
                               const KeyframeCallback& on_keyframe) {
  // Every frame is tracked against the last keyframe only. So the frames
  // after a keyframe are decoded and tracked several at once, speculatively,
  // and decided on in input order; when one becomes a keyframe, those
  // already tracked behind it are tracked again against it. The decisions
  // are the sequential ones, whatever the number of threads.
  std::unique_ptr<KeyframeSelector> selector;
  const auto launch = [this, &selector](FrameAhead* ahead) {
    ahead->reference = selector ? selector->reference() : nullptr;
    ahead->work = std::async(
        std::launch::async, [this, ahead, evaluate = selector.get()] {
          Timer timer;
          SourceFrame& frame = ahead->frame;
          if (!frame.decoded) {
            source_->Decode(&frame);
            const ImageU8& gray = frame.gray;
            if (frame.error.empty() && (gray.width < kMinImageSidePx ||
                                        gray.height < kMinImageSidePx)) {
              std::ostringstream error;
              error << "image " << frame.path.string() << " is " << gray.width
                    << "x" << gray.height << " px; at least " << kMinImageSidePx
                    << " px per side are needed";
              frame.error = error.str();
            }
            ahead->decoding_s = timer.ElapsedSeconds();
            timer.Restart();
          }
          ahead->evaluated = false;
          if (!frame.error.empty() || ahead->reference == nullptr ||
              frame.gray.width != ahead->reference->size.width ||
              frame.gray.height != ahead->reference->size.height) {
            return;
          }
          ahead->decision =
              evaluate->Evaluate(ahead->reference.get(), GrayView(frame.gray));
          ahead->evaluated = true;
          ahead->tracking_s += timer.ElapsedSeconds();
        });
  };
  std::deque<std::unique_ptr<FrameAhead>> window;
  const size_t window_size =
      static_cast<size_t>(NumReadingThreads(options_.reading_threads));
  bool input_left = true;
  const auto refill = [&] {
    while (input_left && window.size() < window_size) {
      auto ahead = std::make_unique<FrameAhead>();
      input_left = source_->Next(&ahead->frame);
      if (!input_left) break;
      launch(ahead.get());
      window.push_back(std::move(ahead));
    }
  };
  // After a new keyframe: what is in flight behind it was tracked against
  // the one before (and may use the selector about to be replaced).
  const auto wait_for_window = [&] {
    for (const auto& ahead : window) ahead->work.wait();
  };
  source_->Start(first_input);
  for (refill(); !window.empty(); refill()) {
    const std::unique_ptr<FrameAhead> ahead = std::move(window.front());
    window.pop_front();
    ahead->work.get();
    const SourceFrame& input = ahead->frame;
    const int i = input.input_index;
    const bool resumed_keyframe = i == resumed_input;
    tally->image_reading_s += ahead->decoding_s;
    tally->keyframe_selection_s += ahead->tracking_s;
    if (!input.error.empty()) {
      if (resumed_keyframe) {
        VGGT_SLAM_THROW_INPUT("cannot resume: the last cached keyframe "
                              << input.path.string()
                              << " is unreadable now: " << input.error);
      }
      LogWarning("skipping " + input.path.string() + ": " + input.error);
      tally->unreadable.push_back(input.path.string() + ": " + input.error);
      progress_->Update(i + 1, StatusLine());
      continue;
    }
    if (!resumed_keyframe) ++tally->num_frames_read;
    const ImageU8& image = input.gray;
    const cv::Mat gray = GrayView(image);
    Timer timer;
    KeyframeDecision decision;
    const std::shared_ptr<const KeyframeReference> reference =
        selector ? selector->reference() : nullptr;
    // A change of image size cannot be tracked: it starts a new keyframe.
    if (reference == nullptr || image.width != reference->size.width ||
        image.height != reference->size.height) {
      if (selector != nullptr) {
        LogVerbose("reconstruct: " + input.name +
                   " changes the image size; it becomes a keyframe");
      }
      wait_for_window();
      selector = std::make_unique<KeyframeSelector>(options_.keyframes);
      decision = selector->Process(gray);
    } else {
      decision = ahead->evaluated && ahead->reference == reference
                     ? ahead->decision
                     : selector->Evaluate(reference.get(), gray);
      selector->Commit(gray, decision);
    }
    if (decision.is_keyframe) {
      wait_for_window();
      for (const auto& later : window) launch(later.get());
    }
    tally->keyframe_selection_s += timer.ElapsedSeconds();
    if (decision.is_keyframe) {
      timer.Restart();
      // A video frame's image file is written here.
      const fs::path path = source_->ImageFile(input);
      tally->image_reading_s += timer.ElapsedSeconds();
      // A resumed run restarts on its last cached keyframe, the overlap
      // frame of the next submap, already known.
      if (!resumed_keyframe) {
        LogVerbose("reconstruct: keyframe " + std::to_string(num_keyframes) +
                   " = " + input.name + " (" + decision.reason + ", " +
                   std::to_string(decision.num_tracked) + " corners, " +
                   FormatFixed(decision.mean_disparity_px, 1) + " px)");
        ++num_keyframes;
        num_keyframes_seen_ = num_keyframes;
      }
      on_keyframe(
          {i, input.name, path, input.timestamp_s, image.width, image.height},
          resumed_keyframe,
          [&] {
            const Timer colour_timer;
            ImageU8 colour = source_->Colour(input);
            tally->image_reading_s += colour_timer.ElapsedSeconds();
            return colour;
          });
    }
    progress_->Update(i + 1, StatusLine());
  }
}

std::string Pipeline::StatusLine() const {
  if (stage_.stage == ReconstructStage::kPredict ||
      stage_.stage == ReconstructStage::kVerify) {
    return std::to_string(result_.stage.num_computed) + " computed, " +
           std::to_string(result_.stage.num_cached) + " cached";
  }
  return std::to_string(num_keyframes_seen_.load()) + " keyframes, " +
         std::to_string(num_submaps_done_.load()) + " submaps, " +
         std::to_string(num_loops_done_.load()) + " loops";
}

std::vector<KeyframeImage> Pipeline::LoadSubmapFrames(int k) {
  std::vector<KeyframeImage> frames;
  const Timer timer;
  for (int keyframe : plan_.submaps.at(k)) {
    frames.push_back(keyframes_.Load(keyframe));
  }
  result_.timings.image_reading_s += timer.ElapsedSeconds();
  return frames;
}

void Pipeline::ComputeSubmap(std::vector<KeyframeImage> frames) {
  const int k = static_cast<int>(result_.submaps.size());
  const SubmapRecord record = PredictSubmap(frames, k);
  keyframes_.AddSubmap(KeyframeIndices(record.prediction));
  Timer timer;
  const fs::path path = SubmapCachePath(cache_dir_, k);
  WriteSubmapRecord(path, record);
  result_.timings.cache_s += timer.ElapsedSeconds();
  const LoopRecord loops = VerifySubmap(k, record.descriptors, frames);
  if (database_ != nullptr) {
    timer.Restart();
    database_->AddSubmap(k, record.descriptors);
    result_.timings.retrieval_s += timer.ElapsedSeconds();
  }
  timer.Restart();
  const fs::path loops_path = LoopCachePath(cache_dir_, k);
  WriteLoopRecord(loops_path, loops);
  result_.timings.cache_s += timer.ElapsedSeconds();
  SubmapSummary summary;
  summary.predictor_s = record.preprocess_s + record.network_s;
  summary.cache_bytes = FileSizeOrZero(path) + FileSizeOrZero(loops_path);
  AddToGraph(record, loops, &summary);
}

SubmapRecord Pipeline::PredictSubmap(const std::vector<KeyframeImage>& frames,
                                     int k) {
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
  for (const std::string& fallback : record.fallbacks) {
    LogWarning("submap " + std::to_string(k) + ": " + fallback);
  }
  return record;
}

LoopRecord Pipeline::VerifySubmap(int k,
                                  const DescriptorMatrix& descriptors,
                                  const std::vector<KeyframeImage>& frames) {
  if (database_ == nullptr) {
    LoopRecord none;
    none.submap_index = k;
    return none;
  }
  const Timer timer;
  const std::vector<LoopCandidate> candidates =
      database_->FindLoopCandidates(k, descriptors);
  result_.timings.retrieval_s += timer.ElapsedSeconds();
  return loop_closer_.Verify(k, candidates, frames);
}

void Pipeline::AddToGraph(const SubmapRecord& record,
                          const LoopRecord& loops,
                          SubmapSummary* summary) {
  const SubmapPrediction& prediction = record.prediction;
  const int k = prediction.submap_index;
  if (semantic_ != nullptr) AddEmbeddings(record);
  summary->submap_index = k;
  summary->first_keyframe = prediction.frames.front().keyframe_index;
  summary->last_keyframe = prediction.frames.back().keyframe_index;
  summary->num_frames = static_cast<int>(prediction.frames.size());
  summary->fallbacks = record.fallbacks;
  summary->fallbacks.insert(
      summary->fallbacks.end(), loops.fallbacks.begin(), loops.fallbacks.end());

  const Timer timer;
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
  const std::vector<LoopAttempt> attempts =
      loop_closer_.Apply(prediction, loops, summary);
  for (const LoopAttempt& attempt : attempts) {
    result_.loops.push_back(attempt);
    if (attempt.accepted) ++result_.num_loops_accepted;
  }
  result_.submaps.push_back(*summary);
  result_.num_submaps = static_cast<int>(result_.submaps.size());
  num_submaps_done_ = result_.num_submaps;
  num_loops_done_ = result_.num_loops_accepted;

  LogInfo(SubmapLogLine(*summary, attempts, database_ != nullptr));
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

void Pipeline::Conclude() {
  Export();
  if (semantic_ != nullptr) WriteEmbeddings();
  result_.num_nodes = graph_.num_nodes();
  result_.num_edges = graph_.num_edges();
  result_.final_cost = graph_.TotalCost();
  for (const SubmapSummary& submap : result_.submaps) {
    result_.cache_bytes += submap.cache_bytes;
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
  std::vector<KeyframeGeometry> geometry;
  for (const KeyframeCamera& camera : cameras) {
    const GraphNode& node = graph_.node(camera.node_id);
    const KeyframeInfo& info = keyframes_.at(camera.keyframe_index);
    ExportCamera out;
    out.image_name = info.name;
    out.timestamp_s = info.timestamp_s;
    out.original_width = info.width;
    out.original_height = info.height;
    out.world_from_cam = camera.world_from_cam;
    // Known intrinsics stay fixed in the output cameras (docs/pipeline.md);
    // the node holds its cached frame's K.
    out.intrinsics = options_.camera_model == CameraModel::kKnown
                         ? node.intrinsics
                         : camera.intrinsics;
    out.confidence_threshold = node.confidence_threshold;
    geometry.push_back({camera.keyframe_index,
                        info.name,
                        fs::absolute(info.path),
                        node.submap_index,
                        node.frame_index,
                        info.width,
                        info.height,
                        graph_.WorldFromNode(camera.node_id),
                        camera.world_from_cam,
                        out.intrinsics,
                        node.confidence_threshold});
    input.cameras.push_back(std::move(out));
  }
  // Each keyframe's maps are read from the cache when the export reaches
  // it, so that the export's memory does not grow with the keyframes.
  input.load_maps = [&](size_t index) {
    const KeyframeCamera& camera = cameras[index];
    const GraphNode& node = graph_.node(camera.node_id);
    const FramePrediction frame = ReadCachedFrame(
        SubmapCachePath(cache_dir_, node.submap_index), node.frame_index);
    ExportMaps maps;
    maps.depth = DepthInRecoveredCamera(
        graph_.WorldFromNode(camera.node_id), frame, camera.world_from_cam);
    maps.confidence = frame.confidence;
    // Colours of the network grid, from the image file (the cache has none).
    ImageU8 grid =
        PreprocessImageU8(ReadImage(keyframes_.at(camera.keyframe_index).path));
    if (grid.width == frame.width() && grid.height == frame.height()) {
      maps.rgb = std::move(grid.pixels);
    }
    return maps;
  };
  ExportOptions exports = options_.exports;
  // The folder was checked (or is being resumed) and holds the cache now.
  exports.overwrite = true;
  result_.exports = vggt_slam::Export(input, exports, options_.output_path);
  // After the export, so that a failed export leaves no geometry behind
  // that refers to it.
  WriteKeyframeGeometry(KeyframeGeometryPath(options_.output_path), geometry);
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
  // Loop pairs are numbered k * (max_loops * lc_rerank_topk) + j above 2^24
  // (loop_closer.h), which must stay an int for 10^5 submaps.
  VGGT_SLAM_CHECK_OPTION_NAMED(
      static_cast<long long>(retrieval.max_loops) * lc_rerank_topk <= 1000,
      "--max_loops",
      retrieval.max_loops,
      "at most 1000 candidates per submap (--max_loops x --lc_rerank_topk)");
  VGGT_SLAM_CHECK_OPTION_NAMED(prefetch_submaps >= 0 && prefetch_submaps <= 64,
                               "--prefetch_submaps",
                               prefetch_submaps,
                               "in [0, 64]");
  VGGT_SLAM_CHECK_OPTION_NAMED(reading_threads >= 0 && reading_threads <= 256,
                               "--reading_threads",
                               reading_threads,
                               "in [0, 256]");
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
                                    const RunProvenance& provenance,
                                    const StageOptions& stage) {
  std::string why;
  if (!options.Check(&why) || !stage.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  Pipeline pipeline(
      options, stage, predictor, extractor, retrieval_note, provenance);
  return pipeline.Run();
}

ReconstructResult Reconstruct(const ReconstructOptions& options,
                              const StageOptions& stage,
                              const RecordedModels* recorded) {
  std::string why;
  if (!options.Check(&why) || !stage.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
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
  const bool starts_cache = stage.stage == ReconstructStage::kAll ||
                            stage.stage == ReconstructStage::kPlan;
  if (starts_cache &&
      (!options.resume || !HasRunManifest(options.output_path / "cache"))) {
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
    return RunReconstruction(options, predictor, &truth, "", provenance, stage);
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
                           provenance,
                           stage);
}

}  // namespace vggt_slam
