#include "vggt_slam/nn/vggt.h"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <atomic>
#include <cstring>
#include <map>

#include "torch_device.h"
#include "vggt_model.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "weights.h"

namespace vggt_slam {
namespace {

// torch 1.13's CPU build lacks some bf16 kernels (ConvTranspose2d in
// particular on machines without oneDNN bf16); the heads then stay float32.
bool CpuConvolutionsSupport(at::ScalarType dtype) {
  try {
    const at::Tensor x =
        at::ones({1, 4, 2, 2}, at::TensorOptions().dtype(dtype));
    const at::Tensor w =
        at::ones({4, 4, 2, 2}, at::TensorOptions().dtype(dtype));
    at::conv_transpose2d(x, w, {}, 2);
    at::conv2d(x, w, {}, 1, 1);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

std::vector<float> ToVector(const at::Tensor& tensor) {
  const at::Tensor cpu = tensor.to(at::kCPU, at::kFloat).contiguous();
  std::vector<float> out(cpu.numel());
  std::memcpy(out.data(), cpu.data_ptr<float>(), out.size() * sizeof(float));
  return out;
}

}  // namespace

HeadPrecision ParseHeadPrecision(const std::string& name) {
  if (name == "auto") return HeadPrecision::kAuto;
  if (name == "fp32") return HeadPrecision::kFp32;
  if (name == "compute") return HeadPrecision::kCompute;
  VGGT_SLAM_THROW_INPUT("unknown head precision '"
                        << name << "'; valid: auto, fp32, compute");
}

const char* HeadPrecisionName(HeadPrecision precision) {
  switch (precision) {
    case HeadPrecision::kAuto:
      return "auto";
    case HeadPrecision::kFp32:
      return "fp32";
    case HeadPrecision::kCompute:
      return "compute";
  }
  return "?";
}

bool VggtOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(num_threads >= 0, num_threads, ">= 0 (0: default)");
  return true;
}

struct VggtPredictor::Impl {
  VggtOptions options;
  VggtConfig config;
  std::filesystem::path weights_path;
  ComputeDevice device = ComputeDevice::kCpu;
  Precision precision = Precision::kFp32;
  bool heads_low = false;
  at::Device torch_device = at::kCPU;
  std::unique_ptr<nn::VggtModel> model;
  mutable std::atomic<int64_t> num_forward_passes{0};

  void CheckPair(const ImageBatch& pair, int layer) const {
    const int depth = config.aggregator.depth;
    if (pair.num_images != 2) {
      VGGT_SLAM_THROW_INPUT("the match score needs exactly 2 frames, got "
                            << pair.num_images);
    }
    if (layer < 0 || layer >= depth) {
      VGGT_SLAM_THROW_INPUT("--layer " << layer << " is not a global block of "
                                       << config.name << " (0.." << depth - 1
                                       << ")");
    }
  }

  // The full network; with capture_layer >= 0 also that global block's q/k.
  VggtPrediction Run(const ImageBatch& frames,
                     int capture_layer,
                     nn::AggregatorOutput* aggregator) const {
    const at::Tensor images = ToDevice(frames);
    nn::VggtRun run;
    run.camera = config.camera_head.enabled;
    run.depth = options.depth_head;
    run.points = options.point_head;
    run.frames_per_chunk = options.dpt_frames_per_chunk;
    if (capture_layer >= 0) run.capture_global_blocks = {capture_layer};
    ++num_forward_passes;
    nn::VggtPredictions out = model->Forward(images, run);
    if (aggregator != nullptr) {
      aggregator->patch_start_index = out.aggregator.patch_start_index;
      aggregator->global_captures = std::move(out.aggregator.global_captures);
    }
    out.aggregator = {};  // free the tokens before the copies below
    VggtPrediction prediction;
    prediction.num_frames = frames.num_images;
    prediction.height = frames.height;
    prediction.width = frames.width;
    if (out.pose_enc.defined()) {
      const auto [extrinsic, intrinsic] = nn::PoseEncodingToExtrinsicIntrinsic(
          out.pose_enc, frames.height, frames.width);
      prediction.pose_enc = ToVector(out.pose_enc);
      prediction.extrinsic = ToVector(extrinsic);
      prediction.intrinsic = ToVector(intrinsic);
    }
    if (out.depth.defined()) {
      prediction.depth = ToVector(out.depth);
      prediction.depth_conf = ToVector(out.depth_conf);
    }
    if (out.world_points.defined()) {
      prediction.world_points = ToVector(out.world_points);
      prediction.world_points_conf = ToVector(out.world_points_conf);
    }
    return prediction;
  }

  static MatchResult Score(const nn::AggregatorOutput& out,
                           int layer,
                           const MatchScoreOptions& options) {
    const nn::AttentionCapture& capture = out.global_captures.at(layer);
    MatchResult result;
    AttentionQk& qk = result.qk;
    qk.num_heads = static_cast<int>(capture.q.size(1));
    qk.tokens_per_frame = static_cast<int>(capture.q.size(2) / 2);
    qk.patch_start = out.patch_start_index;
    qk.head_dim = static_cast<int>(capture.q.size(3));
    qk.q = ToVector(capture.q);
    qk.k = ToVector(capture.k);
    result.score = ComputeMatchScore(qk, options);
    return result;
  }

  at::Tensor ToDevice(const ImageBatch& frames) const {
    const int patch = config.patch_embed.patch_size;
    if (frames.num_images <= 0 || frames.height % patch != 0 ||
        frames.width % patch != 0 ||
        frames.pixels.size() != frames.FrameSize() * frames.num_images) {
      VGGT_SLAM_THROW_INPUT(
          "VGGT needs >= 1 frame of 3 x H x W pixels with H "
          "and W multiples of "
          << patch << "; got " << frames.num_images << " frames of "
          << frames.height << "x" << frames.width);
    }
    return at::from_blob(const_cast<float*>(frames.pixels.data()),
                         {1, frames.num_images, 3, frames.height, frames.width},
                         at::TensorOptions().dtype(at::kFloat))
        .to(torch_device, at::kFloat, false, true);
  }
};

VggtPredictor::VggtPredictor(const VggtOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("VGGT options: " << why);
  Impl& impl = *impl_;
  impl.options = options;
  impl.config = LoadVggtConfigOrDefault(options.model_config);
  if (options.point_head && !impl.config.point_head.enabled) {
    VGGT_SLAM_THROW_INPUT(
        "the point head was requested but the model config "
        "'"
        << impl.config.name << "' disables it");
  }
  if (options.depth_head && !impl.config.depth_head.enabled) {
    VGGT_SLAM_THROW_INPUT(
        "the depth head was requested but the model config "
        "'"
        << impl.config.name << "' disables it");
  }
  impl.weights_path = ResolveVggtWeights(options.model_path, impl.config);
  if (options.num_threads > 0) at::set_num_threads(options.num_threads);
  nn::KeepTensorBuffersOnHeap();
  const nn::TorchPlacement placement =
      nn::ResolvePlacement(options.device, options.precision);
  impl.device = placement.device;
  impl.precision = placement.precision;
  impl.torch_device = placement.torch_device;
  const at::ScalarType compute = placement.compute_dtype;
  const bool cpu = impl.device == ComputeDevice::kCpu;
  bool heads_low = options.heads_precision == HeadPrecision::kCompute ||
                   (options.heads_precision == HeadPrecision::kAuto && cpu);
  if (heads_low && cpu && compute != at::kFloat &&
      !CpuConvolutionsSupport(compute)) {
    if (options.heads_precision == HeadPrecision::kCompute) {
      LogWarning("this libtorch has no " +
                 std::string(PrecisionName(impl.precision)) +
                 " CPU convolutions; the heads run in fp32");
    }
    heads_low = false;
  }
  heads_low = heads_low && compute != at::kFloat;
  impl.heads_low = heads_low;
  impl.model = std::make_unique<nn::VggtModel>(impl.config);
  const auto file = SafetensorsFile::Open(impl.weights_path);
  const at::Device device = impl.torch_device;
  const nn::LoadStats stats = nn::LoadCheckpoint(
      impl.model->params(),
      file,
      impl.config.ignored_weight_prefixes,
      impl.config.name,
      [&](const nn::ParamSlot& slot) {
        const bool aggregator = StartsWith(slot.name, "aggregator.");
        const bool low = slot.low_precision_ok && (aggregator || heads_low);
        return nn::Placement{low ? compute : at::kFloat, device};
      });
  LogVerbose(
      "VGGT '" + impl.config.name + "' from " + impl.weights_path.string() +
      ": " + std::to_string(stats.num_tensors) + " tensors, " +
      std::to_string(stats.num_zero_copy) + " mapped without copy, " +
      std::to_string(stats.bytes_copied >> 20) + " MiB converted; " +
      ComputeDeviceName(impl.device) + " " + PrecisionName(impl.precision) +
      ", heads " + (heads_low ? PrecisionName(impl.precision) : "fp32"));
}

VggtPredictor::~VggtPredictor() = default;

const VggtConfig& VggtPredictor::config() const { return impl_->config; }
ComputeDevice VggtPredictor::device() const { return impl_->device; }
Precision VggtPredictor::precision() const { return impl_->precision; }
bool VggtPredictor::heads_in_compute_precision() const {
  return impl_->heads_low;
}
const std::filesystem::path& VggtPredictor::weights_path() const {
  return impl_->weights_path;
}

VggtPrediction VggtPredictor::Predict(const ImageBatch& frames) const {
  c10::InferenceMode guard;
  return impl_->Run(frames, -1, nullptr);
}

VggtPredictor::MatchResult VggtPredictor::Match(
    const ImageBatch& pair, int layer, const MatchScoreOptions& options) const {
  const Impl& impl = *impl_;
  impl.CheckPair(pair, layer);
  c10::InferenceMode guard;
  nn::AggregatorRun run;
  run.capture_global_blocks = {layer};
  run.stop_after_block = layer;
  ++impl.num_forward_passes;
  const nn::AggregatorOutput out =
      impl.model->aggregator().Forward(impl.ToDevice(pair), run);
  return Impl::Score(out, layer, options);
}

VggtPredictor::PairResult VggtPredictor::PredictPair(
    const ImageBatch& pair, int layer, const MatchScoreOptions& options) const {
  const Impl& impl = *impl_;
  impl.CheckPair(pair, layer);
  c10::InferenceMode guard;
  nn::AggregatorOutput captured;
  PairResult result;
  result.prediction = impl.Run(pair, layer, &captured);
  result.match = Impl::Score(captured, layer, options);
  return result;
}

int64_t VggtPredictor::num_forward_passes() const {
  return impl_->num_forward_passes.load();
}

CheckpointSummary InspectVggtCheckpoint(const VggtConfig& config,
                                        const std::filesystem::path& path) {
  // Declaring the module tree allocates no parameter memory.
  const nn::VggtModel model(config);
  const auto file = SafetensorsFile::Open(path);
  nn::ValidateCheckpoint(
      model.params(), *file, config.ignored_weight_prefixes, config.name);
  CheckpointSummary summary;
  std::map<std::string, size_t> index;
  std::set<std::string> dtypes;
  for (const std::string& name : file->names()) {
    const TensorView& view = file->Get(name);
    const std::string module = name.substr(0, name.find('.'));
    if (!index.count(module)) {
      bool used = true;
      for (const std::string& prefix : config.ignored_weight_prefixes) {
        if (StartsWith(name, prefix)) used = false;
      }
      index[module] = summary.modules.size();
      summary.modules.push_back({module, 0, 0, used});
    }
    CheckpointSummary::Module& entry = summary.modules[index[module]];
    entry.num_parameters += view.NumElements();
    ++entry.num_tensors;
    summary.total_parameters += view.NumElements();
    if (entry.used) summary.used_parameters += view.NumElements();
    dtypes.insert(DTypeName(view.dtype));
  }
  for (const std::string& dtype : dtypes) {
    summary.dtypes += (summary.dtypes.empty() ? "" : ",") + dtype;
  }
  return summary;
}

}  // namespace vggt_slam
