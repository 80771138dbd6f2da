#include "vggt_model.h"

#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

// ImageNet statistics, hard-coded in the reference (not in the checkpoint).
constexpr float kImageMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kImageStd[3] = {0.229f, 0.224f, 0.225f};

BlockOptions AggregatorBlockOptions(const AggregatorConfig& c) {
  BlockOptions options;
  options.attention.dim = c.embed_dim;
  options.attention.num_heads = c.num_heads;
  options.attention.qk_norm = c.qk_norm;
  options.attention.norm_eps = c.layer_norm_eps;
  options.mlp_ratio = c.mlp_ratio;
  options.norm_eps = c.layer_norm_eps;
  options.layer_scale = true;
  return options;
}

std::vector<std::unique_ptr<Block>> MakeBlocks(const Scope& scope,
                                               int count,
                                               const BlockOptions& options,
                                               const Rope2d* rope) {
  std::vector<std::unique_ptr<Block>> blocks;
  for (int i = 0; i < count; ++i) {
    blocks.push_back(
        std::make_unique<Block>(scope / std::to_string(i), options, rope));
  }
  return blocks;
}

std::unique_ptr<Rope2d> MakeRope(const AggregatorConfig& c) {
  return c.rope_frequency > 0 ? std::make_unique<Rope2d>(c.rope_frequency)
                              : nullptr;
}

// F.interpolate(x, size, mode="bilinear", align_corners=True).
at::Tensor ResizeBilinear(const at::Tensor& x, std::vector<int64_t> size) {
  return at::upsample_bilinear2d(
      x, at::OptionalIntArrayRef(size), true, c10::nullopt);
}

// The reference's make_sincos_pos_embed: float64 frequencies 100^(-k/(D/2)),
// [sin, cos] of pos * omega, cast to float32.
at::Tensor SinCosEmbedding(int64_t dim, const at::Tensor& positions) {
  at::Tensor omega =
      at::arange(dim / 2, positions.options().dtype(at::kDouble));
  omega /= dim / 2.0;
  omega = at::pow(100.0, omega).reciprocal();
  const at::Tensor angles =
      at::einsum("m,d->md", {positions.reshape({-1}), omega});
  return at::cat({at::sin(angles), at::cos(angles)}, 1).to(at::kFloat);
}

}  // namespace

at::Tensor AddUvPositionEmbedding(const at::Tensor& x, double aspect_ratio) {
  const int64_t width = x.size(-1);
  const int64_t height = x.size(-2);
  const int64_t channels = x.size(1);
  const double diagonal = std::pow(aspect_ratio * aspect_ratio + 1.0, 0.5);
  const double span_x = aspect_ratio / diagonal;
  const double span_y = 1.0 / diagonal;
  const auto options = x.options().dtype(x.scalar_type());
  const at::Tensor u = at::linspace(-span_x * (width - 1) / width,
                                    span_x * (width - 1) / width,
                                    width,
                                    options);
  const at::Tensor v = at::linspace(-span_y * (height - 1) / height,
                                    span_y * (height - 1) / height,
                                    height,
                                    options);
  const std::vector<at::Tensor> grid = at::meshgrid({u, v}, "xy");
  const at::Tensor uv = at::stack({grid[0], grid[1]}, -1).reshape({-1, 2});
  const at::Tensor embedding =
      at::cat({SinCosEmbedding(channels / 2, uv.select(1, 0)),
               SinCosEmbedding(channels / 2, uv.select(1, 1))},
              -1)
          .view({height, width, channels}) *
      0.1;
  return x + embedding.permute({2, 0, 1}).unsqueeze(0).expand(
                 {x.size(0), -1, -1, -1});
}

// ---------------------------------------------------------------------------
// Aggregator

Aggregator::Tokens::Tokens(const Scope& scope, const VggtConfig& config) {
  const int64_t dim = config.aggregator.embed_dim;
  scope.Add("camera_token", {1, 2, 1, dim}, &camera);
  scope.Add("register_token",
            {1, 2, config.aggregator.num_register_tokens, dim},
            &registers);
}

Aggregator::Aggregator(const Scope& scope, const VggtConfig& config)
    : config_(config.aggregator),
      patch_size_(config.patch_embed.patch_size),
      rope_(MakeRope(config.aggregator)),
      tokens_(scope, config),
      patch_embed_(scope / "patch_embed", config.patch_embed),
      frame_blocks_(MakeBlocks(scope / "frame_blocks",
                               config.aggregator.depth,
                               AggregatorBlockOptions(config.aggregator),
                               rope_.get())),
      global_blocks_(MakeBlocks(scope / "global_blocks",
                                config.aggregator.depth,
                                AggregatorBlockOptions(config.aggregator),
                                rope_.get())) {}

at::Tensor Aggregator::ExpandPerFrame(const at::Tensor& token_sets,
                                      int64_t batch,
                                      int64_t frames) {
  const int64_t count = token_sets.size(2);
  const int64_t dim = token_sets.size(3);
  const at::Tensor first =
      token_sets.narrow(1, 0, 1).expand({batch, 1, count, dim});
  const at::Tensor others =
      token_sets.narrow(1, 1, 1).expand({batch, frames - 1, count, dim});
  return at::cat({first, others}, 1).view({batch * frames, count, dim});
}

AggregatorOutput Aggregator::Forward(const at::Tensor& images,
                                     const AggregatorRun& run) const {
  VGGT_SLAM_CHECK(images.dim() == 5 && images.size(2) == 3,
                  "expected (B, S, 3, H, W) images, got " << images.sizes());
  const int64_t batch = images.size(0);
  const int64_t frames = images.size(1);
  const int64_t height = images.size(3);
  const int64_t width = images.size(4);
  const auto float_options = images.options().dtype(at::kFloat);
  const at::Tensor mean =
      at::from_blob(const_cast<float*>(kImageMean), {1, 1, 3, 1, 1})
          .to(float_options.device());
  const at::Tensor stddev =
      at::from_blob(const_cast<float*>(kImageStd), {1, 1, 3, 1, 1})
          .to(float_options.device());
  const at::Tensor normalized =
      ((images - mean) / stddev).view({batch * frames, 3, height, width});

  AggregatorOutput out;
  const VitFeatures features =
      patch_embed_.ForwardFeatures(normalized, run.keep_debug);
  at::Tensor tokens = at::cat({ExpandPerFrame(tokens_.camera, batch, frames),
                               ExpandPerFrame(tokens_.registers, batch, frames),
                               features.patch_tokens},
                              1);
  const int64_t patch_start = 1 + config_.num_register_tokens;
  out.patch_start_index = static_cast<int>(patch_start);

  // RoPE positions (y + 1, x + 1) of the patches; the special tokens sit at
  // (0, 0), where the rotation is the identity.
  const auto long_options = images.options().dtype(at::kLong);
  const at::Tensor grid_positions =
      at::cartesian_prod({at::arange(height / patch_size_, long_options),
                          at::arange(width / patch_size_, long_options)})
          .view({1, -1, 2})
          .expand({batch * frames, -1, 2})
          .clone();
  const at::Tensor positions =
      at::cat({at::zeros({batch * frames, patch_start, 2}, long_options),
               grid_positions + 1},
              1);
  const int64_t num_tokens = tokens.size(1);
  const int64_t dim = tokens.size(2);
  const at::Tensor global_positions =
      positions.view({batch, frames * num_tokens, 2});
  out.global_positions = global_positions;
  if (run.keep_debug) {
    out.images_normalized = normalized;
    out.patch_tokens = features.patch_tokens;
    out.tokens_block0_in = tokens;
    out.positions = positions;
  }

  const int depth = static_cast<int>(frame_blocks_.size());
  const int last = run.stop_after_block >= 0
                       ? std::min(run.stop_after_block, depth - 1)
                       : depth - 1;
  out.layers.resize(depth);
  for (int i = 0; i <= last; ++i) {
    tokens = (*frame_blocks_[i])(tokens.view({batch * frames, num_tokens, dim}),
                                 positions);
    const at::Tensor frame_out = tokens.view({batch, frames, num_tokens, dim});
    AttentionCapture* capture = nullptr;
    if (run.capture_global_blocks.count(i)) {
      capture = &out.global_captures[i];
    }
    tokens =
        (*global_blocks_[i])(tokens.view({batch, frames * num_tokens, dim}),
                             global_positions,
                             capture);
    if (run.keep_all_layers || run.keep_layers.count(i)) {
      out.layers[i] = at::cat(
          {frame_out, tokens.view({batch, frames, num_tokens, dim})}, -1);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// Camera head

CameraHead::Tokens::Tokens(const Scope& scope) {
  scope.Add("empty_pose_tokens", {1, 1, 9}, &empty_pose);
}

namespace {
BlockOptions CameraTrunkOptions(const CameraHeadConfig& c, int dim) {
  BlockOptions options;
  options.attention.dim = dim;
  options.attention.num_heads = c.num_heads;
  options.mlp_ratio = c.mlp_ratio;
  options.norm_eps = c.layer_norm_eps;
  options.layer_scale = true;
  return options;
}
}  // namespace

CameraHead::CameraHead(const Scope& scope,
                       const CameraHeadConfig& config,
                       int dim_in)
    : config_(config),
      tokens_(scope),
      trunk_(MakeBlocks(scope / "trunk",
                        config.trunk_depth,
                        CameraTrunkOptions(config, dim_in),
                        nullptr)),
      token_norm_(scope / "token_norm", dim_in, config.layer_norm_eps),
      trunk_norm_(scope / "trunk_norm", dim_in, config.layer_norm_eps),
      embed_pose_(scope / "embed_pose", 9, dim_in),
      modulation_(scope / "poseLN_modulation" / "1", dim_in, 3 * dim_in),
      pose_branch_(scope / "pose_branch", dim_in, dim_in / 2, 9),
      adaln_norm_(scope / "adaln_norm", dim_in, config.adaln_eps, false) {}

std::vector<at::Tensor> CameraHead::Forward(const at::Tensor& last_layer,
                                            CameraHeadDebug* debug) const {
  const at::Tensor pose_tokens = token_norm_(last_layer.select(2, 0));
  const int64_t batch = pose_tokens.size(0);
  const int64_t frames = pose_tokens.size(1);
  if (debug) debug->token_norm_out = pose_tokens;
  const at::Tensor normed_tokens = adaln_norm_(pose_tokens);
  std::vector<at::Tensor> activated;
  at::Tensor raw;  // accumulated pre-activation encoding
  for (int iteration = 0; iteration < config_.num_iterations; ++iteration) {
    const at::Tensor input =
        raw.defined()
            ? embed_pose_(raw)
            : embed_pose_(tokens_.empty_pose.expand({batch, frames, -1}));
    const std::vector<at::Tensor> modulation =
        modulation_(at::silu(input)).chunk(3, -1);
    const at::Tensor& shift = modulation[0];
    const at::Tensor& scale = modulation[1];
    const at::Tensor& gate = modulation[2];
    at::Tensor x = gate * (normed_tokens * (scale + 1) + shift) + pose_tokens;
    for (const auto& block : trunk_) x = (*block)(x);
    if (debug) debug->trunk_out.push_back(x);
    const at::Tensor delta = pose_branch_(trunk_norm_(x));
    raw = raw.defined() ? raw + delta : delta;
    // Translation and quaternion stay linear; the field of view is ReLU'd.
    activated.push_back(
        at::cat({raw.narrow(-1, 0, 7), at::relu(raw.narrow(-1, 7, 2))}, -1));
  }
  return activated;
}

// ---------------------------------------------------------------------------
// DPT head

DptHead::ResidualConvUnit::ResidualConvUnit(const Scope& scope,
                                            int64_t features)
    : conv1_(scope / "conv1", features, features, 3, 1, 1),
      conv2_(scope / "conv2", features, features, 3, 1, 1) {}

at::Tensor DptHead::ResidualConvUnit::operator()(const at::Tensor& x) const {
  // The reference applies nn.ReLU(inplace=True) to its input first, so the
  // skip connection adds relu(x), not x.
  const at::Tensor rectified = at::relu(x);
  return conv2_(at::relu(conv1_(rectified))) + rectified;
}

namespace {
std::unique_ptr<DptHead::ResidualConvUnit> MakeUnit(const Scope& scope,
                                                    int64_t features,
                                                    bool enabled) {
  return enabled ? std::make_unique<DptHead::ResidualConvUnit>(scope, features)
                 : nullptr;
}
}  // namespace

DptHead::FusionBlock::FusionBlock(const Scope& scope,
                                  int64_t features,
                                  bool has_residual)
    : out_conv_(scope / "out_conv", features, features, 1),
      unit1_(MakeUnit(scope / "resConfUnit1", features, has_residual)),
      unit2_(scope / "resConfUnit2", features) {}

at::Tensor DptHead::FusionBlock::operator()(const at::Tensor& x,
                                            const at::Tensor& skip,
                                            std::vector<int64_t> size) const {
  at::Tensor out = x;
  if (unit1_) out = out + (*unit1_)(skip);
  out = unit2_(out);
  if (size.empty()) size = {out.size(2) * 2, out.size(3) * 2};
  return out_conv_(ResizeBilinear(out, size));
}

DptHead::DptHead(const Scope& scope,
                 const DptHeadConfig& config,
                 int dim_in,
                 int patch_size)
    : config_(config),
      patch_size_(patch_size),
      norm_(scope / "norm", dim_in, config.layer_norm_eps) {
  const auto& oc = config.out_channels;
  for (int i = 0; i < 4; ++i) {
    projects_.push_back(std::make_unique<Conv2d>(
        scope / "projects" / std::to_string(i), dim_in, oc[i], 1));
  }
  const Scope resize = scope / "resize_layers";
  resize0_ = std::make_unique<ConvTranspose2d>(resize / "0", oc[0], 4);
  resize1_ = std::make_unique<ConvTranspose2d>(resize / "1", oc[1], 2);
  resize3_ = std::make_unique<Conv2d>(resize / "3", oc[3], oc[3], 3, 2, 1);
  const Scope scratch = scope / "scratch";
  for (int i = 0; i < 4; ++i) {
    layer_rn_.push_back(std::make_unique<Conv2d>(
        scratch / ("layer" + std::to_string(i + 1) + "_rn"),
        oc[i],
        config.features,
        3,
        1,
        1,
        false));
  }
  for (int i = 1; i <= 4; ++i) {
    refinenets_.push_back(std::make_unique<FusionBlock>(
        scratch / ("refinenet" + std::to_string(i)), config.features, i < 4));
  }
  output_conv1_ = std::make_unique<Conv2d>(
      scratch / "output_conv1", config.features, config.features / 2, 3, 1, 1);
  const Scope conv2 = scratch / "output_conv2";
  output_conv2a_ =
      std::make_unique<Conv2d>(conv2 / "0", config.features / 2, 32, 3, 1, 1);
  output_conv2b_ =
      std::make_unique<Conv2d>(conv2 / "2", 32, config.output_dim, 1);
}

DptOutput DptHead::Forward(const std::vector<at::Tensor>& layers,
                           int64_t height,
                           int64_t width,
                           int patch_start_index,
                           int frames_per_chunk,
                           DptDebug* debug) const {
  const int64_t frames = layers.at(config_.intermediate_layers[0]).size(1);
  if (frames_per_chunk <= 0 || frames_per_chunk >= frames) {
    return ForwardChunk(
        layers, 0, frames, height, width, patch_start_index, debug);
  }
  std::vector<at::Tensor> values, confidences;
  for (int64_t begin = 0; begin < frames; begin += frames_per_chunk) {
    const int64_t end = std::min<int64_t>(begin + frames_per_chunk, frames);
    DptOutput chunk = ForwardChunk(layers,
                                   begin,
                                   end,
                                   height,
                                   width,
                                   patch_start_index,
                                   begin == 0 ? debug : nullptr);
    values.push_back(std::move(chunk.values));
    confidences.push_back(std::move(chunk.confidence));
  }
  return {at::cat(values, 1), at::cat(confidences, 1)};
}

DptOutput DptHead::ForwardChunk(const std::vector<at::Tensor>& layers,
                                int64_t frame_begin,
                                int64_t frame_end,
                                int64_t height,
                                int64_t width,
                                int patch_start_index,
                                DptDebug* debug) const {
  const int64_t patch_h = height / patch_size_;
  const int64_t patch_w = width / patch_size_;
  const double aspect_ratio = static_cast<double>(width) / height;
  std::vector<at::Tensor> stages;
  for (int i = 0; i < 4; ++i) {
    const at::Tensor& layer = layers.at(config_.intermediate_layers[i]);
    VGGT_SLAM_CHECK(layer.defined(),
                    "aggregator output " << config_.intermediate_layers[i]
                                         << " was not kept");
    const int64_t batch = layer.size(0);
    at::Tensor x =
        layer.narrow(2, patch_start_index, layer.size(2) - patch_start_index)
            .narrow(1, frame_begin, frame_end - frame_begin);
    x = x.reshape({batch * (frame_end - frame_begin), -1, x.size(-1)});
    x = norm_(x);
    x = x.permute({0, 2, 1}).reshape({x.size(0), x.size(-1), patch_h, patch_w});
    x = (*projects_[i])(x);
    if (config_.pos_embed) x = AddUvPositionEmbedding(x, aspect_ratio);
    if (i == 0) x = (*resize0_)(x);
    if (i == 1) x = (*resize1_)(x);
    if (i == 3) x = (*resize3_)(x);
    if (debug) debug->stage_resized.push_back(x);
    stages.push_back(std::move(x));
  }
  std::vector<at::Tensor> rn;
  for (int i = 0; i < 4; ++i) rn.push_back((*layer_rn_[i])(stages[i]));
  stages.clear();
  auto size_of = [](const at::Tensor& t) {
    return std::vector<int64_t>{t.size(2), t.size(3)};
  };
  at::Tensor out = (*refinenets_[3])(rn[3], {}, size_of(rn[2]));
  if (debug) debug->refinenet_out[4] = out;
  out = (*refinenets_[2])(out, rn[2], size_of(rn[1]));
  if (debug) debug->refinenet_out[3] = out;
  out = (*refinenets_[1])(out, rn[1], size_of(rn[0]));
  if (debug) debug->refinenet_out[2] = out;
  out = (*refinenets_[0])(out, rn[0], {});
  if (debug) debug->refinenet_out[1] = out;
  rn.clear();
  out = (*output_conv1_)(out);
  if (debug) debug->output_conv1_out = out;
  out = ResizeBilinear(out, {patch_h * patch_size_, patch_w * patch_size_});
  if (config_.pos_embed) out = AddUvPositionEmbedding(out, aspect_ratio);
  out = (*output_conv2b_)(at::relu((*output_conv2a_)(out)));
  if (out.scalar_type() != at::kFloat) out = out.to(at::kFloat);
  if (debug) debug->output_conv2_out = out;

  const at::Tensor fmap = out.permute({0, 2, 3, 1});
  const int64_t channels = fmap.size(-1);
  const at::Tensor raw_values = fmap.narrow(-1, 0, channels - 1);
  const at::Tensor raw_conf = fmap.select(-1, channels - 1);
  at::Tensor values;
  switch (config_.activation) {
    case DptActivation::kExp:
      values = at::exp(raw_values);
      break;
    case DptActivation::kInvLog:
      values = at::sign(raw_values) * at::expm1(at::abs(raw_values));
      break;
    case DptActivation::kLinear:
      values = raw_values;
      break;
  }
  at::Tensor conf;
  switch (config_.conf_activation) {
    case DptConfActivation::kExpPlusOne:
      conf = raw_conf.exp() + 1;
      break;
    case DptConfActivation::kExp:
      conf = raw_conf.exp();
      break;
    case DptConfActivation::kSigmoid:
      conf = at::sigmoid(raw_conf);
      break;
  }
  const int64_t batch = layers.at(config_.intermediate_layers[0]).size(0);
  const int64_t frames = frame_end - frame_begin;
  std::vector<int64_t> value_shape = {batch, frames};
  for (int d = 1; d < values.dim(); ++d) value_shape.push_back(values.size(d));
  std::vector<int64_t> conf_shape = {batch, frames};
  for (int d = 1; d < conf.dim(); ++d) conf_shape.push_back(conf.size(d));
  return {values.view(value_shape), conf.view(conf_shape)};
}

// ---------------------------------------------------------------------------
// VGGT

VggtModel::VggtModel(const VggtConfig& config) : config_(config) {
  std::string why;
  VGGT_SLAM_CHECK(config.Check(&why), why);
  const Scope root(&params_, "");
  const int dim_in = 2 * config.aggregator.embed_dim;
  const int patch = config.patch_embed.patch_size;
  aggregator_ = std::make_unique<Aggregator>(root / "aggregator", config);
  if (config.camera_head.enabled) {
    camera_head_ = std::make_unique<CameraHead>(
        root / "camera_head", config.camera_head, dim_in);
  }
  if (config.point_head.enabled) {
    point_head_ = std::make_unique<DptHead>(
        root / "point_head", config.point_head, dim_in, patch);
  }
  if (config.depth_head.enabled) {
    depth_head_ = std::make_unique<DptHead>(
        root / "depth_head", config.depth_head, dim_in, patch);
  }
}

VggtPredictions VggtModel::Forward(const at::Tensor& images,
                                   const VggtRun& run) const {
  const at::Tensor batch_images =
      images.dim() == 4 ? images.unsqueeze(0) : images;
  const int64_t height = batch_images.size(3);
  const int64_t width = batch_images.size(4);
  const int last_layer = config_.aggregator.depth - 1;
  const DptHead* depth = run.depth ? depth_head_.get() : nullptr;
  const DptHead* points = run.points ? point_head_.get() : nullptr;
  const CameraHead* camera = run.camera ? camera_head_.get() : nullptr;
  VGGT_SLAM_CHECK(!run.depth || depth, "the model has no depth head");
  VGGT_SLAM_CHECK(!run.points || points, "the model has no point head");
  VGGT_SLAM_CHECK(!run.camera || camera, "the model has no camera head");

  AggregatorRun aggregator_run;
  aggregator_run.keep_all_layers = run.keep_all_layers;
  aggregator_run.capture_global_blocks = run.capture_global_blocks;
  if (camera) aggregator_run.keep_layers.insert(last_layer);
  for (const DptHead* head : {depth, points}) {
    if (!head) continue;
    for (int layer : head->config().intermediate_layers) {
      aggregator_run.keep_layers.insert(layer);
    }
  }
  VggtPredictions out;
  out.aggregator = aggregator_->Forward(batch_images, aggregator_run);
  const auto& layers = out.aggregator.layers;
  const int patch_start = out.aggregator.patch_start_index;
  if (camera) {
    out.pose_enc_list = camera->Forward(layers[last_layer]);
    out.pose_enc = out.pose_enc_list.back();
  }
  if (depth) {
    DptOutput d = depth->Forward(
        layers, height, width, patch_start, run.frames_per_chunk);
    out.depth = std::move(d.values);
    out.depth_conf = std::move(d.confidence);
  }
  if (points) {
    DptOutput p = points->Forward(
        layers, height, width, patch_start, run.frames_per_chunk);
    out.world_points = std::move(p.values);
    out.world_points_conf = std::move(p.confidence);
  }
  return out;
}

std::pair<at::Tensor, at::Tensor> PoseEncodingToExtrinsicIntrinsic(
    const at::Tensor& pose_enc, int64_t height, int64_t width) {
  const at::Tensor translation = pose_enc.narrow(-1, 0, 3);
  const at::Tensor quat = pose_enc.narrow(-1, 3, 4);
  const at::Tensor fov_h = pose_enc.select(-1, 7);
  const at::Tensor fov_w = pose_enc.select(-1, 8);
  // quat_to_mat (x, y, z, w), with 2 / |q|^2 so that it tolerates |q| != 1.
  const std::vector<at::Tensor> q = quat.unbind(-1);
  const at::Tensor &i = q[0], &j = q[1], &k = q[2], &r = q[3];
  const at::Tensor two_s = (quat * quat).sum(-1).reciprocal() * 2.0;
  const at::Tensor rotation = at::stack({1 - two_s * (j * j + k * k),
                                         two_s * (i * j - k * r),
                                         two_s * (i * k + j * r),
                                         two_s * (i * j + k * r),
                                         1 - two_s * (i * i + k * k),
                                         two_s * (j * k - i * r),
                                         two_s * (i * k - j * r),
                                         two_s * (j * k + i * r),
                                         1 - two_s * (i * i + j * j)},
                                        -1);
  std::vector<int64_t> matrix_shape(pose_enc.sizes().begin(),
                                    pose_enc.sizes().end() - 1);
  matrix_shape.push_back(3);
  matrix_shape.push_back(3);
  const at::Tensor extrinsic =
      at::cat({rotation.reshape(matrix_shape), translation.unsqueeze(-1)}, -1);
  // (H / 2) / tan(fov / 2), written as Python evaluates a float divided by a
  // tensor: reciprocal, then multiply.
  const at::Tensor fy = at::tan(fov_h / 2.0).reciprocal() * (height / 2.0);
  const at::Tensor fx = at::tan(fov_w / 2.0).reciprocal() * (width / 2.0);
  at::Tensor intrinsic = at::zeros(matrix_shape, pose_enc.options());
  intrinsic.select(-2, 0).select(-1, 0).copy_(fx);
  intrinsic.select(-2, 1).select(-1, 1).copy_(fy);
  intrinsic.select(-2, 0).select(-1, 2).fill_(width / 2.0);
  intrinsic.select(-2, 1).select(-1, 2).fill_(height / 2.0);
  intrinsic.select(-2, 2).select(-1, 2).fill_(1.0);
  return {extrinsic, intrinsic};
}

}  // namespace vggt_slam::nn
