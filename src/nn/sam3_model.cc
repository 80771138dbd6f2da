#include "sam3_model.h"

#include <cmath>

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

at::Tensor CastLike(const at::Tensor& x, const at::Tensor& like) {
  return x.scalar_type() == like.scalar_type() ? x : x.to(like.scalar_type());
}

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
  scope.Add("weight", {in, out, 2, 2}, &weight, true);
  scope.Add("bias", {out}, &bias, true);
}

at::Tensor Sam3Upsample::operator()(const at::Tensor& x) const {
  return at::conv_transpose2d(CastLike(x, weight), weight, bias, 2);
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

at::Tensor Sam3SinePositions(int64_t d, int64_t h, int64_t w) {
  const at::TensorOptions f32 = at::TensorOptions().dtype(at::kFloat);
  const int64_t feats = d / 2;
  const double scale = 2 * M_PI;
  const double eps = 1e-6;
  const at::Tensor y =
      at::arange(1, h + 1, f32) / (static_cast<double>(h) + eps) * scale;
  const at::Tensor x =
      at::arange(1, w + 1, f32) / (static_cast<double>(w) + eps) * scale;
  const at::Tensor dim_t =
      at::pow(10000.0,
              2 * at::div(at::arange(feats, f32), 2, "floor") /
                  static_cast<double>(feats));
  // (n, feats): sin of the even channels interleaved with cos of the odd.
  auto encode = [&](const at::Tensor& t) {
    const at::Tensor p = t.unsqueeze(-1) / dim_t;
    return at::stack(
               {p.slice(-1, 0, feats, 2).sin(), p.slice(-1, 1, feats, 2).cos()},
               -1)
        .flatten(-2);
  };
  const at::Tensor pos_y = encode(y).unsqueeze(1).expand({h, w, feats});
  const at::Tensor pos_x = encode(x).unsqueeze(0).expand({h, w, feats});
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
