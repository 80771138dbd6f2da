// `vggt-slam reconstruct`: the whole method (METHOD.md §1) on a folder of
// images, streamed submap by submap:
//
//   images ─► keyframes (§2) ─► submaps with overlap (§3) ─► predictor
//     ─► graph + Levenberg-Marquardt after every submap (§4)
//     ─► retrieval ─► 2-frame match score ─► loop-closure submap (§5)
//     ─► cache (OUT/cache/) ─► global reconstruction (§6) ─► exports + report
//
// docs/pipeline.md describes the stages, the fallbacks, the cache and resume.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "vggt_slam/backend/submap_graph.h"
#include "vggt_slam/frontend/keyframes.h"
#include "vggt_slam/frontend/retrieval.h"
#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/io/export.h"
#include "vggt_slam/nn/match_score.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/pipeline/cache.h"
#include "vggt_slam/pipeline/image_input.h"
#include "vggt_slam/pipeline/model_files.h"
#include "vggt_slam/pipeline/salad_descriptor_extractor.h"
#include "vggt_slam/pipeline/sim_predictor.h"
#include "vggt_slam/pipeline/stages.h"

namespace vggt_slam {

enum class CameraModel {
  kAuto,   // the network's intrinsics
  kKnown,  // the user's (--intrinsics), fixed in inter edges and outputs
};
// "auto" | "known"; throws InputError naming --camera_model otherwise.
CameraModel ParseCameraModel(const std::string& name);
const char* CameraModelName(CameraModel model);

// Parses "fx,fy,cx,cy" (pixels of the original images, COLMAP's convention:
// the centre of the upper-left pixel is at (0.5, 0.5)). Throws InputError
// naming --intrinsics unless there are four finite numbers with fx, fy > 0.
std::array<double, 4> ParseIntrinsics(const std::string& text);

enum class PredictorKind {
  kVggt,  // the network (--model_path, --model_config)
  kSim,   // the submap simulator on an RGB-D dataset (tests, benchmarks)
};
PredictorKind ParsePredictorKind(const std::string& name);
const char* PredictorKindName(PredictorKind kind);

struct ReconstructOptions {
  // Input folder (images, or a TUM dataset folder with rgb.txt); or:
  std::filesystem::path image_path;
  // Input video (mp4, avi, mov, mkv; io/video.h). Exactly one of the two.
  std::filesystem::path video_path;
  // Output folder (sparse/0, dense/points.ply, trajectory, report, cache).
  std::filesystem::path output_path;
  // --image_stride, --video_fps_stride, --max_image_count.
  ImageInputOptions input;
  // Keyframe selection (METHOD.md §2; --min_disparity).
  KeyframeSelectorOptions keyframes;
  // New keyframes per submap (METHOD.md §3).
  int submap_size = 16;
  // Graph: --alignment, --conf_threshold (backend.conf_threshold_percent).
  BackendOptions backend;
  // Retrieval: --lc_threshold, --max_loops.
  RetrievalOptions retrieval;
  // A loop candidate is accepted when its match score is at least this.
  double match_threshold = 0.85;
  // Global-attention block of the match score (METHOD.md §5; 0-based).
  int match_layer = kDefaultMatchLayer;
  // --match_formula: the authors' released formula (default) or the paper's.
  MatchFormula match_formula = MatchFormula::kReleased;
  // --lc_rerank_topk: retrieval candidates scored with alpha per accepted
  // loop; the best-scoring one is kept (1: every candidate on its own).
  int lc_rerank_topk = 1;
  // --export_loop_plots: one match plot per loop candidate under
  // OUT/loops/ (kVggt only; match_plot.h).
  bool export_loop_plots = false;
  // --camera_model and --intrinsics (fx, fy, cx, cy in original pixels).
  CameraModel camera_model = CameraModel::kAuto;
  std::array<double, 4> intrinsics = {0.0, 0.0, 0.0, 0.0};
  // Exports: --output_type, --export_mvs, --voxel_size, --overwrite.
  ExportOptions exports;
  // Continue from the cached submaps of an earlier run into output_path.
  // Submaps decoded and keyframe-selected ahead of the network, on a thread
  // of their own (--prefetch_submaps); 0: everything on one thread, one
  // stage after another. The results do not depend on it.
  int prefetch_submaps = 2;
  // Frames decoded and tracked at once by the keyframe selection
  // (--reading_threads), ahead of its decisions; 0: one per CPU core, at
  // most 8. The results do not depend on it. Each frame is tracked on one
  // thread, so this is how tracking uses several cores (docs/pipeline.md).
  int reading_threads = 0;
  bool resume = false;
  // Which predictor runs the submaps.
  PredictorKind predictor = PredictorKind::kVggt;
  // The network (kVggt).
  VggtOptions vggt;
  // SALAD checkpoint for retrieval; empty: loop closure is off (kVggt).
  std::filesystem::path retrieval_model_path;
  // SALAD config JSON; empty: the built-in salad-dinov2-b14.
  std::filesystem::path retrieval_model_config;
  // --salad_input: SALAD describes the VGGT crop (released) or the original.
  SaladInput salad_input = SaladInput::kVggtCrop;
  // The simulator (kSim; it also supplies ground-truth descriptors).
  SimPredictorOptions sim;
  // PE-Core checkpoint for keyframe embeddings (open-set queries, METHOD.md
  // §7; OUT/semantic/); empty: no embeddings. Runs on vggt.device with
  // vggt.num_threads.
  std::filesystem::path semantic_model_path;
  // PE-Core config JSON; empty: the built-in pe-core-l14-336.
  std::filesystem::path semantic_model_config;

  bool Check(std::string* why) const;
};

// Wall-clock seconds per stage, summed over the run.
struct StageTimings {
  double image_reading_s = 0.0;       // decoding the input images
  double keyframe_selection_s = 0.0;  // grey conversion and optical flow
  double preprocessing_s = 0.0;       // network input preparation
  double network_s = 0.0;             // submap predictions
  double retrieval_s = 0.0;           // descriptors and database search
  double verification_s = 0.0;        // match scores and loop-pair predictions
  double optimisation_s = 0.0;        // graph edges and Levenberg-Marquardt
  double semantic_s = 0.0;            // keyframe embeddings (PE-Core)
  double cache_s = 0.0;               // writing and reading OUT/cache
  double export_s = 0.0;              // global reconstruction and exports
  // The network side waiting for the reading side (--prefetch_submaps > 0;
  // the reading side's own time is in image_reading and keyframe_selection).
  double input_wait_s = 0.0;
  // Of it, the wait for the first submap, which nothing can hide: the
  // network cannot start before its keyframes are chosen.
  double first_input_wait_s = 0.0;
  double total_s = 0.0;
};

// What happened to one regular submap.
struct SubmapSummary {
  int submap_index = -1;
  int first_keyframe = -1;
  int last_keyframe = -1;
  int num_frames = 0;
  bool from_cache = false;  // replayed from OUT/cache by --resume
  // Inter edge (none for submap 0): relative scale and the pixels used.
  double scale = 1.0;
  std::string scale_pixels;
  int scale_num_pixels = 0;
  float confidence_threshold = 0.0f;
  SolveSummary solve;                     // after adding the submap
  std::vector<SolveSummary> loop_solves;  // after each accepted loop
  std::vector<std::string> fallbacks;
  double predictor_s =
      0.0;                 // preprocessing + network (of the run that made it)
  size_t cache_bytes = 0;  // its cache file
};

// Where a run's result came from beyond its options.
struct RunProvenance {
  // The model files, by content (model_files.h).
  std::vector<ModelFile> model_files;
  // What the options leave to the machine, as resolved: "auto" device and
  // precisions, the default config and weights; (key, value) in order.
  std::vector<std::pair<std::string, std::string>> resolved;
};

// The model files of an earlier run (`--options_from`): a rerun refuses a
// file with other content, naming `source`.
struct RecordedModels {
  std::string source;
  std::vector<ModelFile> files;
};

// The keyframe embeddings of a run (--semantic_model_path).
struct SemanticSummary {
  std::string model;     // KeyframeEmbedder::Describe(); "" when off
  std::string model_id;  // its ModelId()
  int num_embeddings = 0;
  std::filesystem::path path;  // the embeddings file
};

// What one stage of a staged run did (stages.h).
struct StageSummary {
  ReconstructStage stage = ReconstructStage::kAll;
  Shard shard;
  int num_computed = 0;  // submaps this task computed (plan: planned)
  int num_cached = 0;    // submaps found done in the cache (--resume)
  // Set when another task held the shard and this one waited for it: that
  // task's note (host, pid, Slurm job).
  std::string waited_for;
};

// A --video_path input, as read (report.json "input").
struct VideoSummary {
  std::filesystem::path path;  // empty: the input was images
  double fps = 0.0;            // the container's; 0: none given
  int announced_frames = 0;    // the container's frame count; 0: none given
  int frames_decoded = 0;      // handed out by the reader, before the stride
  // The video stopped before its announced frame count (truncated or
  // corrupt): everything up to last_good_frame was used.
  bool ended_early = false;
  int last_good_frame = -1;  // index in the video
  double last_good_timestamp_s = 0.0;
  std::string warning;  // the one line logged when it ended early
};

struct ReconstructResult {
  StageSummary stage;
  std::string predictor;  // Describe() of the predictor
  std::string retrieval;  // of the descriptor extractor, or why it is off
  SemanticSummary semantic;
  RunProvenance provenance;
  // Images found (video: frames decoded) before stride and count limit.
  int num_listed = 0;
  int num_images = 0;  // images to read (video: frames kept)
  int num_non_images = 0;
  VideoSummary video;
  std::vector<std::string> unreadable;  // "file: reason"
  int num_frames_read = 0;              // decoded successfully (this run)
  int num_keyframes = 0;
  int num_submaps = 0;
  int num_resumed_submaps = 0;
  std::vector<LoopAttempt> loops;  // every candidate, in order
  int num_loops_accepted = 0;
  int num_nodes = 0;
  int num_edges = 0;
  double final_cost = 0.0;
  std::vector<SubmapSummary> submaps;
  ExportSummary exports;
  StageTimings timings;
  size_t peak_rss_bytes = 0;  // VmHWM at the end
  // The CUDA allocator's peak over the run; 0 on the CPU.
  size_t peak_cuda_bytes = 0;
  size_t cache_bytes = 0;  // all cache files
};

// Runs everything with the predictor and retrieval the options name, writes
// the outputs and OUT/report.json. Throws InputError (one line naming the
// file or option) for bad input.
// With `recorded`, refuses (InputError) model files whose content differs
// from the recorded ones.
// `stage` picks one stage of a staged run (stages.h); the default runs them
// all in this process.
ReconstructResult Reconstruct(const ReconstructOptions& options,
                              const StageOptions& stage = {},
                              const RecordedModels* recorded = nullptr);

// The same with a given predictor and optional descriptor extractor (nullptr:
// no loop closure); `retrieval_note` is reported when extractor is null.
ReconstructResult RunReconstruction(const ReconstructOptions& options,
                                    SubmapPredictor& predictor,
                                    DescriptorExtractor* extractor,
                                    const std::string& retrieval_note,
                                    const RunProvenance& provenance = {},
                                    const StageOptions& stage = {});

}  // namespace vggt_slam
