#include "sam3_model.h"

#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

int64_t MlpWidth(int64_t width, double ratio) {
  return static_cast<int64_t>(width * ratio);  // Python's int(): truncation
}

// (B, H, W, C) -> (B * windows, s, s, C), zero padded to whole windows.
at::Tensor WindowPartition(const at::Tensor& x, int64_t s) {
  const int64_t b = x.size(0), h = x.size(1), w = x.size(2), c = x.size(3);
  const int64_t pad_h = (s - h % s) % s, pad_w = (s - w % s) % s;
  const at::Tensor padded =
      pad_h || pad_w ? at::constant_pad_nd(x, {0, 0, 0, pad_w, 0, pad_h}) : x;
  const int64_t hp = h + pad_h, wp = w + pad_w;
  return padded.view({b, hp / s, s, wp / s, s, c})
      .permute({0, 1, 3, 2, 4, 5})
      .reshape({-1, s, s, c});
}

// The inverse, cropping the padding away.
at::Tensor WindowUnpartition(const at::Tensor& windows,
                             int64_t s,
                             int64_t h,
                             int64_t w) {
  const int64_t hp = (h + s - 1) / s * s, wp = (w + s - 1) / s * s;
  const int64_t b = windows.size(0) / (hp / s * (wp / s));
  const at::Tensor x = windows.reshape({b, hp / s, wp / s, s, s, -1})
                           .permute({0, 1, 3, 2, 4, 5})
                           .reshape({b, hp, wp, -1});
  return hp > h || wp > w ? x.narrow(1, 0, h).narrow(2, 0, w) : x;
}

// apply_rotary_enc: channel pairs as complex numbers times the table, in
// float32, back in t's dtype.
at::Tensor ApplyComplexRope(const at::Tensor& t, const at::Tensor& rope) {
  std::vector<int64_t> pairs = t.sizes().vec();
  pairs.back() /= 2;
  pairs.push_back(2);
  const at::Tensor z = at::view_as_complex(t.to(at::kFloat).reshape(pairs));
  return at::view_as_real(z * rope).flatten(-2).to(t.scalar_type());
}

}  // namespace

at::Tensor Sam3AxialRope(int64_t head_dim,
                         int64_t side,
                         double scale,
                         double theta) {
  // The reference's float32 op sequence: theta ** (arange(0, d, 4) / d),
  // reciprocal, outer product with the scaled positions, polar.
  const at::TensorOptions f32 = at::TensorOptions().dtype(at::kFloat);
  const at::Tensor exponents = at::arange(0, head_dim, 4, f32.dtype(at::kLong))
                                   .narrow(0, 0, head_dim / 4)
                                   .to(at::kFloat) /
                               static_cast<double>(head_dim);
  const at::Tensor freqs = at::reciprocal(at::pow(theta, exponents));
  const at::Tensor t = at::arange(side * side, f32);
  const at::Tensor tx = at::remainder(t, static_cast<double>(side)) * scale;
  const at::Tensor ty = at::div(t, static_cast<double>(side), "floor") * scale;
  auto polar = [](const at::Tensor& angles) {
    return at::polar(at::ones_like(angles), angles);
  };
  return at::cat({polar(at::outer(tx, freqs)), polar(at::outer(ty, freqs))},
                 -1);
}

Sam3VitAttention::Sam3VitAttention(const Scope& scope,
                                   int64_t dim,
                                   int64_t heads)
    : dim_(dim),
      heads_(heads),
      qkv_(scope / "qkv", dim, 3 * dim),
      proj_(scope / "proj", dim, dim) {}

at::Tensor Sam3VitAttention::operator()(const at::Tensor& x,
                                        const at::Tensor& rope) const {
  const int64_t b = x.size(0), h = x.size(1), w = x.size(2);
  const std::vector<at::Tensor> qkv = qkv_(x)
                                          .reshape({b, h * w, 3, heads_, -1})
                                          .permute({2, 0, 3, 1, 4})
                                          .unbind(0);
  const at::Tensor q = ApplyComplexRope(qkv[0], rope);
  const at::Tensor k = ApplyComplexRope(qkv[1], rope);
  const at::Tensor out = ScaledDotProductAttention(q, k, qkv[2]);
  return proj_(out.reshape({b, heads_, h, w, -1})
                   .permute({0, 2, 3, 1, 4})
                   .reshape({b, h, w, dim_}));
}

Sam3VitBlock::Sam3VitBlock(const Scope& scope,
                           const Sam3VisionConfig& config,
                           int window_size)
    : window_size_(window_size),
      norm1_(scope / "norm1", config.width, config.layer_norm_eps),
      attn_(scope / "attn", config.width, config.heads),
      norm2_(scope / "norm2", config.width, config.layer_norm_eps),
      mlp_(scope / "mlp",
           config.width,
           MlpWidth(config.width, config.mlp_ratio),
           config.width) {}

at::Tensor Sam3VitBlock::operator()(const at::Tensor& x,
                                    const at::Tensor& rope) const {
  at::Tensor y = norm1_(x);
  if (window_size_ > 0) {
    const int64_t h = x.size(1), w = x.size(2);
    y = WindowUnpartition(
        attn_(WindowPartition(y, window_size_), rope), window_size_, h, w);
  } else {
    y = attn_(y, rope);
  }
  const at::Tensor out = x + y.to(at::kFloat);
  return out + mlp_(norm2_(out)).to(at::kFloat);
}

Sam3Vit::Sam3Vit(const Scope& scope, const Sam3VisionConfig& config)
    : config_(config),
      patch_embed_(
          [&] {
            const int64_t g = config.pretrain_grid_size();
            scope.Add("pos_embed", {1, g * g + 1, config.width}, &pos_embed_);
            return scope / "patch_embed" / "proj";
          }(),
          3,
          config.width,
          config.patch_size,
          config.patch_size,
          0,
          /*bias=*/false),
      ln_pre_(
          [&] {
            for (int i = 0; i < config.layers; ++i) {
              blocks_.push_back(std::make_unique<Sam3VitBlock>(
                  scope / "blocks" / std::to_string(i),
                  config,
                  config.IsGlobal(i) ? 0 : config.window_size));
            }
            return scope / "ln_pre";
          }(),
          config.width,
          config.layer_norm_eps) {
  // Windowed blocks turn RoPE over one window; global blocks over the whole
  // grid, positions scaled back to the window's range (use_interp_rope).
  const int64_t head_dim = config.width / config.heads;
  const int64_t grid = config.grid_size();
  window_rope_ =
      Sam3AxialRope(head_dim, config.window_size, 1.0, config.rope_theta);
  global_rope_ = Sam3AxialRope(
      head_dim,
      grid,
      static_cast<double>(config.window_size) / static_cast<double>(grid),
      config.rope_theta);
}

at::Tensor Sam3Vit::TiledPositions(int64_t grid) const {
  const int64_t g = config_.pretrain_grid_size();
  const at::Tensor table =
      pos_embed_.narrow(1, 1, g * g).reshape({1, g, g, -1});
  if (g == grid) return table;
  const int64_t reps = grid / g + 1;
  return table.repeat({1, reps, reps, 1}).narrow(1, 0, grid).narrow(2, 0, grid);
}

at::Tensor Sam3Vit::operator()(const at::Tensor& images) const {
  const int64_t grid = config_.grid_size();
  if (images.dim() != 4 || images.size(1) != 3 ||
      images.size(2) != config_.image_size ||
      images.size(3) != config_.image_size) {
    VGGT_SLAM_THROW_INPUT("SAM 3 expects images of shape (B, 3, "
                          << config_.image_size << ", " << config_.image_size
                          << "), got " << images.sizes());
  }
  at::Tensor x = patch_embed_(images).permute({0, 2, 3, 1}).to(at::kFloat);
  x = ln_pre_(x + TiledPositions(grid));
  const at::Tensor window_rope = window_rope_.to(x.device());
  const at::Tensor global_rope = global_rope_.to(x.device());
  for (const auto& block : blocks_) {
    x = (*block)(x, block->window_size() > 0 ? window_rope : global_rope);
  }
  return x.permute({0, 3, 1, 2});
}

Sam3Upsample::Sam3Upsample(const Scope& scope, int64_t in, int64_t out) {
  // Always float32: libtorch 1.13's CPU build has no bf16 transposed
  // convolution, and these two small layers cost little.
  scope.Add("weight", {in, out, 2, 2}, &weight);
  scope.Add("bias", {out}, &bias);
}

at::Tensor Sam3Upsample::operator()(const at::Tensor& x) const {
  return at::conv_transpose2d(CastTo(x, weight), weight, bias, 2);
}

namespace {
int64_t LevelInput(int64_t dim, double scale) {
  return scale == 4.0 ? dim / 4 : scale == 2.0 ? dim / 2 : dim;
}
}  // namespace

Sam3Neck::Level::Level(const Scope& scope,
                       int64_t in,
                       int64_t d_model,
                       double scale)
    : conv_1x1(
          [&] {
            if (scale == 4.0) {
              up0 = std::make_unique<Sam3Upsample>(
                  scope / "dconv_2x2_0", in, in / 2);
              up1 = std::make_unique<Sam3Upsample>(
                  scope / "dconv_2x2_1", in / 2, in / 4);
            } else if (scale == 2.0) {
              up0 = std::make_unique<Sam3Upsample>(
                  scope / "dconv_2x2", in, in / 2);
            }
            return scope / "conv_1x1";
          }(),
          LevelInput(in, scale),
          d_model,
          1),
      conv_3x3(scope / "conv_3x3", d_model, d_model, 3, 1, 1) {}

Sam3Neck::Sam3Neck(const Scope& scope, int64_t vit_width, int64_t d_model) {
  const double scales[] = {4.0, 2.0, 1.0, 0.5};
  for (int i = 0; i < 4; ++i) {
    levels_.push_back(std::make_unique<Level>(
        scope / "convs" / std::to_string(i), vit_width, d_model, scales[i]));
  }
}

std::vector<at::Tensor> Sam3Neck::operator()(const at::Tensor& features) const {
  std::vector<at::Tensor> out;
  for (int i = 0; i < 3; ++i) {  // not the dropped 0.5x level
    const Level& level = *levels_[i];
    at::Tensor x = features;
    if (level.up0) x = (*level.up0)(x);
    if (level.up1) x = (*level.up1)(at::gelu(x));
    out.push_back(level.conv_3x3(level.conv_1x1(x)).to(at::kFloat));
  }
  return out;
}

namespace {

constexpr double kTwoPi = 6.283185307179586;

// t (...) -> (..., feats): t / 10000^(2 floor(j / 2) / feats), sin of the
// even channels interleaved with cos of the odd (position_encoding.py and
// gen_sineembed_for_position share it).
at::Tensor SineEncode(const at::Tensor& t, int64_t feats) {
  const at::TensorOptions f32 = t.options().dtype(at::kFloat);
  const at::Tensor dim_t =
      at::pow(10000.0,
              2 * at::div(at::arange(feats, f32), 2, "floor") /
                  static_cast<double>(feats));
  const at::Tensor p = t.unsqueeze(-1) / dim_t;
  return at::stack(
             {p.slice(-1, 0, feats, 2).sin(), p.slice(-1, 1, feats, 2).cos()},
             -1)
      .flatten(-2);
}

}  // namespace

at::Tensor Sam3SinePositions(int64_t d, int64_t h, int64_t w) {
  const at::TensorOptions f32 = at::TensorOptions().dtype(at::kFloat);
  const int64_t feats = d / 2;
  const double eps = 1e-6;
  const at::Tensor y =
      at::arange(1, h + 1, f32) / (static_cast<double>(h) + eps) * kTwoPi;
  const at::Tensor x =
      at::arange(1, w + 1, f32) / (static_cast<double>(w) + eps) * kTwoPi;
  const at::Tensor pos_y =
      SineEncode(y, feats).unsqueeze(1).expand({h, w, feats});
  const at::Tensor pos_x =
      SineEncode(x, feats).unsqueeze(0).expand({h, w, feats});
  return at::cat({pos_y, pos_x}, -1)
      .permute({2, 0, 1})
      .unsqueeze(0)
      .contiguous();
}

Sam3TextEncoder::Own::Own(const Scope& scope, const Sam3TextConfig& config) {
  scope.Add("positional_embedding",
            {config.context_length, config.width},
            &positional_embedding);
  // Unused by the detector (it takes every token, unpooled); 512 is
  // TextTransformer's default output width, which VETextEncoder keeps.
  scope.Add("text_projection", {config.width, 512}, &text_projection);
}

Sam3TextEncoder::Sam3TextEncoder(const Scope& scope,
                                 const Sam3TextConfig& config,
                                 int64_t d_model)
    : config_(config),
      own_(scope / "encoder", config),
      ln_final_(
          [&] {
            const Scope encoder = scope / "encoder";
            encoder.Add("token_embedding.weight",
                        {config.vocab_size, config.width},
                        &token_embedding_);
            for (int i = 0; i < config.layers; ++i) {
              blocks_.push_back(std::make_unique<PeBlock>(
                  encoder / "transformer" / "resblocks" / std::to_string(i),
                  config.width,
                  config.heads,
                  config.mlp_ratio,
                  config.layer_norm_eps));
            }
            return encoder / "ln_final";
          }(),
          config.width,
          config.layer_norm_eps),
      resizer_(scope / "resizer", config.width, d_model) {}

at::Tensor Sam3TextEncoder::Encode(const at::Tensor& tokens) const {
  const int64_t length = tokens.size(1);
  if (tokens.dim() != 2 || length > config_.context_length) {
    VGGT_SLAM_THROW_INPUT(
        "SAM 3's text encoder takes (B, L) token ids with L <= "
        << config_.context_length << ", got " << tokens.sizes());
  }
  at::Tensor x = at::embedding(token_embedding_, tokens) +
                 own_.positional_embedding.narrow(0, 0, length);
  const at::Tensor causal =
      at::full({length, length}, -INFINITY, x.options()).triu(1);
  for (const auto& block : blocks_) x = (*block)(x, {}, causal);
  return ln_final_(x);
}

at::Tensor Sam3TextEncoder::operator()(const at::Tensor& tokens) const {
  return resizer_(Encode(tokens)).to(at::kFloat);
}

Sam3Mlp::Sam3Mlp(
    const Scope& scope, int64_t in, int64_t hidden, int64_t out, int layers) {
  for (int i = 0; i < layers; ++i) {
    layers_.push_back(
        std::make_unique<Linear>(scope / "layers" / std::to_string(i),
                                 i == 0 ? in : hidden,
                                 i == layers - 1 ? out : hidden));
  }
}

at::Tensor Sam3Mlp::operator()(const at::Tensor& x) const {
  at::Tensor y = x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    y = (*layers_[i])(y);
    if (i + 1 < layers_.size()) y = at::relu(y);
  }
  return y.to(at::kFloat);
}

at::Tensor Sam3PaddingBias(const at::Tensor& padding) {
  return at::zeros(padding.sizes(), padding.options().dtype(at::kFloat))
      .masked_fill(padding, -INFINITY)
      .unsqueeze(1)
      .unsqueeze(1);
}

at::Tensor Sam3BoxesToXyxy(const at::Tensor& b) {
  const std::vector<at::Tensor> c = b.unbind(-1);
  return at::stack({c[0] - 0.5 * c[2],
                    c[1] - 0.5 * c[3],
                    c[0] + 0.5 * c[2],
                    c[1] + 0.5 * c[3]},
                   -1);
}

namespace {

// model_misc.py inverse_sigmoid with eps 1e-3.
at::Tensor InverseSigmoid(const at::Tensor& x) {
  const at::Tensor c = x.clamp(0, 1);
  return at::log(c.clamp_min(1e-3) / (1 - c).clamp_min(1e-3));
}

}  // namespace

Sam3EncoderLayer::Sam3EncoderLayer(const Scope& scope,
                                   const Sam3DetectorConfig& c,
                                   bool pos_at_self_attn,
                                   bool pos_at_cross_keys)
    : pos_at_self_attn_(pos_at_self_attn),
      pos_at_cross_keys_(pos_at_cross_keys),
      self_attn_(scope / "self_attn", c.d_model, c.heads),
      cross_attn_image_(scope / "cross_attn_image", c.d_model, c.heads),
      linear1_(scope / "linear1", c.d_model, c.ffn_dim),
      linear2_(scope / "linear2", c.ffn_dim, c.d_model),
      norm1_(scope / "norm1", c.d_model, 1e-5),
      norm2_(scope / "norm2", c.d_model, 1e-5),
      norm3_(scope / "norm3", c.d_model, 1e-5) {}

at::Tensor Sam3EncoderLayer::operator()(const at::Tensor& tgt,
                                        const at::Tensor& query_pos,
                                        const at::Tensor& memory,
                                        const at::Tensor& memory_pos,
                                        const at::Tensor& memory_bias) const {
  const at::Tensor normed = norm1_(tgt);
  const at::Tensor q = pos_at_self_attn_ ? normed + query_pos : normed;
  at::Tensor x = tgt + self_attn_.Attend(q, q, normed, {}).to(at::kFloat);
  const at::Tensor keys = pos_at_cross_keys_ ? memory + memory_pos : memory;
  x = x + cross_attn_image_.Attend(norm2_(x), keys, memory, memory_bias)
              .to(at::kFloat);
  return x + linear2_(at::relu(linear1_(norm3_(x)))).to(at::kFloat);
}

Sam3GeometryEncoder::PromptProjections::PromptProjections(const Scope& scope,
                                                          int64_t d)
    : points_direct_project(
          [&] {
            scope.Add("label_embed.weight", {2, d}, &label_embed);
            return scope / "points_direct_project";
          }(),
          2,
          d),
      points_pool_project(scope / "points_pool_project", d, d),
      points_pos_enc_project(scope / "points_pos_enc_project", d, d),
      boxes_direct_project(scope / "boxes_direct_project", 4, d),
      boxes_pool_project(scope / "boxes_pool_project", d, d, 7),
      boxes_pos_enc_project(scope / "boxes_pos_enc_project", d + 2, d) {}

Sam3GeometryEncoder::Sam3GeometryEncoder(const Scope& scope,
                                         const Sam3DetectorConfig& c)
    : prompts_(
          [&] {
            scope.Add("cls_embed.weight", {1, c.d_model}, &cls_embed_);
            return scope;
          }(),
          c.d_model),
      final_proj_(scope / "final_proj", c.d_model, c.d_model),
      norm_(scope / "norm", c.d_model, 1e-5),
      img_pre_norm_(scope / "img_pre_norm", c.d_model, 1e-5),
      encode_norm_(
          [&] {
            for (int i = 0; i < c.geometry_layers; ++i) {
              layers_.push_back(std::make_unique<Sam3EncoderLayer>(
                  scope / "encode" / std::to_string(i),
                  c,
                  /*pos_at_self_attn=*/false,
                  /*pos_at_cross_keys=*/true));
            }
            return scope / "encode_norm";
          }(),
          c.d_model,
          1e-5) {}

at::Tensor Sam3GeometryEncoder::EncodeEmpty(const at::Tensor& image,
                                            const at::Tensor& image_pos) const {
  const int64_t batch = image.size(0);
  at::Tensor x = norm_(final_proj_(cls_embed_.unsqueeze(0)))
                     .expand({batch, 1, cls_embed_.size(1)});
  for (const auto& layer : layers_) x = (*layer)(x, {}, image, image_pos, {});
  return encode_norm_(x);
}

Sam3FusionEncoder::Sam3FusionEncoder(const Scope& scope,
                                     const Sam3DetectorConfig& c) {
  for (int i = 0; i < c.encoder_layers; ++i) {
    layers_.push_back(
        std::make_unique<Sam3EncoderLayer>(scope / "layers" / std::to_string(i),
                                           c,
                                           /*pos_at_self_attn=*/true,
                                           /*pos_at_cross_keys=*/false));
  }
}

at::Tensor Sam3FusionEncoder::operator()(const at::Tensor& image,
                                         const at::Tensor& pos,
                                         const at::Tensor& prompt,
                                         const at::Tensor& prompt_bias) const {
  at::Tensor x = image;
  for (const auto& layer : layers_)
    x = (*layer)(x, pos, prompt, {}, prompt_bias);
  return x;
}

Sam3DecoderLayer::Sam3DecoderLayer(const Scope& scope,
                                   const Sam3DetectorConfig& c)
    : cross_attn_(scope / "cross_attn", c.d_model, c.heads),
      norm1_(scope / "norm1", c.d_model, 1e-5),
      ca_text_(scope / "ca_text", c.d_model, c.heads),
      catext_norm_(scope / "catext_norm", c.d_model, 1e-5),
      self_attn_(scope / "self_attn", c.d_model, c.heads),
      norm2_(scope / "norm2", c.d_model, 1e-5),
      linear1_(scope / "linear1", c.d_model, c.ffn_dim),
      linear2_(scope / "linear2", c.ffn_dim, c.d_model),
      norm3_(scope / "norm3", c.d_model, 1e-5) {}

at::Tensor Sam3DecoderLayer::operator()(const at::Tensor& x_in,
                                        const at::Tensor& pos,
                                        const at::Tensor& prompt,
                                        const at::Tensor& prompt_bias,
                                        const at::Tensor& memory,
                                        const at::Tensor& memory_pos,
                                        const at::Tensor& box_bias) const {
  const at::Tensor q = x_in + pos;
  at::Tensor x =
      norm2_(x_in + self_attn_.Attend(q, q, x_in, {}).to(at::kFloat));
  x = catext_norm_(
      x + ca_text_.Attend(x + pos, prompt, prompt, prompt_bias).to(at::kFloat));
  x = norm1_(x +
             cross_attn_.Attend(x + pos, memory + memory_pos, memory, box_bias)
                 .to(at::kFloat));
  return norm3_(x + linear2_(at::relu(linear1_(x))).to(at::kFloat));
}

Sam3Decoder::Sam3Decoder(const Scope& scope, const Sam3DetectorConfig& c)
    : config_(c),
      norm_(
          [&] {
            for (int i = 0; i < c.decoder_layers; ++i) {
              layers_.push_back(std::make_unique<Sam3DecoderLayer>(
                  scope / "layers" / std::to_string(i), c));
            }
            return scope / "norm";
          }(),
          c.d_model,
          1e-5),
      bbox_embed_(scope / "bbox_embed", c.d_model, c.d_model, 4, 3),
      box_rpb_x_(
          [&] {
            scope.Add("query_embed.weight",
                      {c.num_queries, c.d_model},
                      &query_embed_);
            scope.Add("reference_points.weight",
                      {c.num_queries, 4},
                      &reference_points_);
            return scope / "boxRPB_embed_x";
          }(),
          2,
          c.d_model,
          c.heads,
          2),
      box_rpb_y_(scope / "boxRPB_embed_y", 2, c.d_model, c.heads, 2),
      presence_head_(
          [&] {
            scope.Add(
                "presence_token.weight", {1, c.d_model}, &presence_token_);
            return scope / "presence_token_head";
          }(),
          c.d_model,
          c.d_model,
          1,
          3),
      presence_out_norm_(scope / "presence_token_out_norm", c.d_model, 1e-5),
      ref_point_head_(
          scope / "ref_point_head", 2 * c.d_model, c.d_model, c.d_model, 2) {}

at::Tensor Sam3Decoder::BoxBias(const at::Tensor& boxes,
                                int64_t h,
                                int64_t w) const {
  const at::Tensor xyxy = Sam3BoxesToXyxy(boxes);  // (B, Q, 4)
  const at::TensorOptions f32 = boxes.options().dtype(at::kFloat);
  // Offsets of every row (column) from the box's two edges, squashed on a
  // log scale: sign(8 d) log2(|8 d| + 1) / log2(8).
  auto deltas = [&](int64_t n, int64_t first) {
    const at::Tensor coords = at::arange(0, n, f32) / static_cast<double>(n);
    const at::Tensor edges = xyxy.slice(-1, first, 4, 2);  // (B, Q, 2)
    const at::Tensor d = (coords.view({1, 1, n, 1}) - edges.unsqueeze(2)) * 8;
    return at::sign(d) * at::log2(d.abs() + 1.0) / 3.0;
  };
  const at::Tensor dy = box_rpb_y_(deltas(h, 1));  // (B, Q, h, heads)
  const at::Tensor dx = box_rpb_x_(deltas(w, 0));  // (B, Q, w, heads)
  return (dy.unsqueeze(3) + dx.unsqueeze(2))
      .flatten(2, 3)
      .permute({0, 3, 1, 2})
      .contiguous();
}

at::Tensor Sam3Decoder::RefineBoxes(const at::Tensor& reference,
                                    const at::Tensor& hs) const {
  return at::sigmoid(bbox_embed_(hs) + InverseSigmoid(reference));
}

Sam3DecoderOutput Sam3Decoder::operator()(const at::Tensor& memory,
                                          const at::Tensor& memory_pos,
                                          int64_t h,
                                          int64_t w,
                                          const at::Tensor& prompt,
                                          const at::Tensor& prompt_bias) const {
  const int64_t batch = memory.size(0);
  const int64_t d = config_.d_model;
  const int64_t queries = config_.num_queries;
  at::Tensor tgt = query_embed_.unsqueeze(0).expand({batch, queries, d});
  at::Tensor boxes =
      at::sigmoid(reference_points_).unsqueeze(0).expand({batch, queries, 4});
  at::Tensor presence = presence_token_.unsqueeze(0).expand({batch, 1, d});
  // The presence token takes part with zero position and zero box bias.
  const at::Tensor no_pos = at::zeros({batch, 1, d}, tgt.options());
  const at::Tensor no_bias =
      at::zeros({batch, config_.heads, 1, h * w}, tgt.options());
  std::vector<at::Tensor> hs, references, presence_logits;
  for (const auto& layer : layers_) {
    references.push_back(boxes);
    // gen_sineembed_for_position of (cx, cy, w, h), ordered y, x, w, h.
    std::vector<at::Tensor> sines;
    for (int64_t coordinate : {1, 0, 2, 3}) {
      sines.push_back(SineEncode(boxes.select(-1, coordinate) * kTwoPi, d / 2));
    }
    const at::Tensor query_pos = ref_point_head_(at::cat(sines, -1));
    const at::Tensor x = (*layer)(at::cat({presence, tgt}, 1),
                                  at::cat({no_pos, query_pos}, 1),
                                  prompt,
                                  prompt_bias,
                                  memory,
                                  memory_pos,
                                  at::cat({no_bias, BoxBias(boxes, h, w)}, 2));
    presence = x.narrow(1, 0, 1);
    tgt = x.narrow(1, 1, queries);
    const at::Tensor normed = norm_(tgt);
    boxes = RefineBoxes(boxes, normed);
    hs.push_back(normed);
    presence_logits.push_back(
        presence_head_(presence_out_norm_(presence)).flatten());
  }
  return {at::stack(hs), at::stack(references), at::stack(presence_logits)};
}

Sam3Scoring::Sam3Scoring(const Scope& scope, const Sam3DetectorConfig& c)
    : prompt_mlp_(
          scope / "prompt_mlp", c.d_model, c.scoring_hidden_dim, c.d_model, 2),
      prompt_out_norm_(scope / "prompt_mlp" / "out_norm", c.d_model, 1e-5),
      prompt_proj_(scope / "prompt_proj", c.d_model, c.d_model),
      hs_proj_(scope / "hs_proj", c.d_model, c.d_model),
      scale_(1.0 / std::sqrt(static_cast<double>(c.d_model))) {}

at::Tensor Sam3Scoring::operator()(const at::Tensor& hs,
                                   const at::Tensor& prompt,
                                   const at::Tensor& padding) const {
  const at::Tensor p = prompt_out_norm_(prompt_mlp_(prompt) + prompt);
  const at::Tensor valid = padding.logical_not().to(at::kFloat).unsqueeze(-1);
  const at::Tensor pooled =
      (p * valid).sum(1) / valid.sum(1).clamp_min(1.0);  // (B, d)
  const at::Tensor scores =
      at::matmul(hs_proj_(hs).to(at::kFloat),
                 prompt_proj_(pooled).to(at::kFloat).unsqueeze(-1)) *
      scale_;
  return scores.clamp(-12.0, 12.0);
}

Sam3MaskHead::Sam3MaskHead(const Scope& scope, const Sam3DetectorConfig& c)
    : mask_embed_(
          [&] {
            // PixelDecoder(num_upsampling_stages=3): three conv + GroupNorm
            // stages, of which the two pyramid steps use the first two.
            const Scope decoder = scope / "pixel_decoder";
            norm_weights_.resize(3);
            norm_biases_.resize(3);
            for (int i = 0; i < 3; ++i) {
              convs_.push_back(std::make_unique<Conv2d>(
                  decoder / "conv_layers" / std::to_string(i),
                  c.d_model,
                  c.d_model,
                  3,
                  1,
                  1));
            }
            for (int i = 0; i < 3; ++i) {
              const Scope norm = decoder / "norms" / std::to_string(i);
              norm.Add("weight", {c.d_model}, &norm_weights_[i]);
              norm.Add("bias", {c.d_model}, &norm_biases_[i]);
            }
            return scope / "mask_predictor" / "mask_embed";
          }(),
          c.d_model,
          c.d_model,
          c.d_model,
          3),
      cross_attend_prompt_(scope / "cross_attend_prompt", c.d_model, c.heads),
      cross_attn_norm_(scope / "cross_attn_norm", c.d_model, 1e-5),
      semantic_seg_head_(scope / "semantic_seg_head", c.d_model, 1, 1),
      instance_seg_head_(scope / "instance_seg_head", c.d_model, c.d_model, 1) {
}

Sam3MaskOutput Sam3MaskHead::operator()(const std::vector<at::Tensor>& levels,
                                        const at::Tensor& memory,
                                        const at::Tensor& prompt,
                                        const at::Tensor& prompt_bias,
                                        const at::Tensor& queries) const {
  const at::Tensor attended =
      memory +
      cross_attend_prompt_
          .Attend(cross_attn_norm_(memory), prompt, prompt, prompt_bias)
          .to(at::kFloat);
  const at::Tensor& last = levels.back();
  at::Tensor x = attended.transpose(1, 2).reshape(last.sizes());
  for (size_t i = 0; i + 1 < levels.size(); ++i) {
    const at::Tensor& finer = levels[levels.size() - 2 - i];
    x = finer + at::upsample_nearest2d(x, {finer.size(2), finer.size(3)});
    x = at::relu(at::group_norm((*convs_[i])(x).to(at::kFloat),
                                8,
                                norm_weights_[i],
                                norm_biases_[i],
                                1e-5));
  }
  Sam3MaskOutput out;
  out.pixel_embed = x;
  out.semantic_seg = semantic_seg_head_(x).to(at::kFloat);
  const at::Tensor instances = instance_seg_head_(x).to(at::kFloat);
  out.masks = at::einsum("bqc,bchw->bqhw", {mask_embed_(queries), instances});
  return out;
}

Sam3Model::Sam3Model(const Sam3Config& config) : config_(config) {
  std::string why;
  if (!config.Check(&why)) {
    VGGT_SLAM_THROW_INPUT("invalid SAM 3 model config: " << why);
  }
  const Scope root(&params_, kPrefix);
  const Scope backbone = root / "backbone";
  vit_ = std::make_unique<Sam3Vit>(backbone / "vision_backbone" / "trunk",
                                   config.vision);
  neck_ = std::make_unique<Sam3Neck>(backbone / "vision_backbone",
                                     config.vision.width,
                                     config.detector.d_model);
  text_ = std::make_unique<Sam3TextEncoder>(
      backbone / "language_backbone", config.text, config.detector.d_model);
  const Sam3DetectorConfig& d = config.detector;
  geometry_ =
      std::make_unique<Sam3GeometryEncoder>(root / "geometry_encoder", d);
  encoder_ =
      std::make_unique<Sam3FusionEncoder>(root / "transformer" / "encoder", d);
  decoder_ = std::make_unique<Sam3Decoder>(root / "transformer" / "decoder", d);
  mask_head_ = std::make_unique<Sam3MaskHead>(root / "segmentation_head", d);
  scoring_ = std::make_unique<Sam3Scoring>(root / "dot_prod_scoring", d);
}

Sam3Detection Sam3Model::Detect(const Sam3Backbone& image,
                                const at::Tensor& tokens) const {
  const at::Tensor& level = image.levels.back();
  const int64_t batch = level.size(0), h = level.size(2), w = level.size(3);
  if (tokens.dim() != 2 || tokens.size(0) != batch) {
    VGGT_SLAM_THROW_INPUT("SAM 3 needs one token row per image: got "
                          << tokens.sizes() << " for " << batch << " images");
  }
  // Batch-first token sequences of the 1x level.
  const at::Tensor feats = level.flatten(2).transpose(1, 2);
  const at::Tensor pos =
      image.positions.expand({batch, -1, -1, -1}).flatten(2).transpose(1, 2);
  Sam3Detection out;
  out.text = (*text_)(tokens);
  out.geometry = geometry_->EncodeEmpty(feats, pos);
  // The prompt: every text token (padding masked), then the geometry CLS.
  const at::Tensor prompt = at::cat({out.text, out.geometry}, 1);
  const at::Tensor padding = at::cat(
      {tokens.eq(0), at::zeros({batch, 1}, tokens.options().dtype(at::kBool))},
      1);
  const at::Tensor bias = Sam3PaddingBias(padding);
  out.memory = (*encoder_)(feats, pos, prompt, bias);
  out.decoder = (*decoder_)(out.memory, pos, h, w, prompt, bias);
  out.scores = (*scoring_)(out.decoder.hs, prompt, padding);
  out.mask =
      (*mask_head_)(image.levels, out.memory, prompt, bias, out.decoder.hs[-1]);
  out.logits = out.scores[-1].squeeze(-1);
  out.boxes = decoder_->RefineBoxes(out.decoder.reference_boxes[-1],
                                    out.decoder.hs[-1]);
  out.presence_logit = out.decoder.presence_logits[-1];
  return out;
}

Sam3Backbone Sam3Model::EncodeImage(const at::Tensor& images) const {
  Sam3Backbone out;
  out.vit = (*vit_)(images);
  out.levels = (*neck_)(out.vit);
  const at::Tensor& last = out.levels.back();
  out.positions =
      Sam3SinePositions(config_.detector.d_model, last.size(2), last.size(3))
          .to(last.device());
  return out;
}

}  // namespace vggt_slam::nn
