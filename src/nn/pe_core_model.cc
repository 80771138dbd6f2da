#include "pe_core_model.h"

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::nn {
namespace {

// PE's rotate_half: pairs (t0, t1) -> (-t1, t0) along the last dimension.
at::Tensor RotatePairs(const at::Tensor& t) {
  const at::Tensor pairs = t.unflatten(-1, {-1, 2});
  return at::stack({-pairs.select(-1, 1), pairs.select(-1, 0)}, -1).flatten(-2);
}

// apply_rotary_emb over the whole head, in float32, back in t's dtype.
at::Tensor ApplyRope(const at::Tensor& t, const at::Tensor& angles) {
  const at::Tensor x = t.to(at::kFloat);
  return (x * angles.cos() + RotatePairs(x) * angles.sin()).to(t.scalar_type());
}

std::vector<std::unique_ptr<PeBlock>> MakeBlocks(const Scope& scope,
                                                 int layers,
                                                 int64_t width,
                                                 int64_t heads,
                                                 double mlp_ratio,
                                                 double eps) {
  std::vector<std::unique_ptr<PeBlock>> blocks;
  for (int i = 0; i < layers; ++i) {
    blocks.push_back(std::make_unique<PeBlock>(
        scope / "resblocks" / std::to_string(i), width, heads, mlp_ratio, eps));
  }
  return blocks;
}

int64_t MlpWidth(int64_t width, double ratio) {
  return static_cast<int64_t>(width * ratio);  // Python's int(): truncation
}

}  // namespace

// nn.MultiheadAttention's in_proj_* come before out_proj in state_dict
// order, so they are declared on the way to constructing out_proj_.
namespace {
const Scope& AddInProjection(const Scope& scope,
                             int64_t dim,
                             at::Tensor* weight,
                             at::Tensor* bias) {
  scope.Add("in_proj_weight", {3 * dim, dim}, weight, true);
  scope.Add("in_proj_bias", {3 * dim}, bias, true);
  return scope;
}
}  // namespace

PeAttention::PeAttention(const Scope& scope, int64_t dim, int64_t heads)
    : dim_(dim),
      heads_(heads),
      out_proj_(AddInProjection(scope, dim, &in_proj_weight_, &in_proj_bias_) /
                    "out_proj",
                dim,
                dim) {}

at::Tensor PeAttention::operator()(const at::Tensor& query,
                                   const at::Tensor& memory,
                                   const at::Tensor& rope,
                                   const at::Tensor& mask) const {
  return Run(query, memory, memory, rope, mask);
}

at::Tensor PeAttention::Attend(const at::Tensor& query,
                               const at::Tensor& key,
                               const at::Tensor& value,
                               const at::Tensor& mask) const {
  return Run(query, key, value, {}, mask);
}

at::Tensor PeAttention::Run(const at::Tensor& query,
                            const at::Tensor& key,
                            const at::Tensor& value,
                            const at::Tensor& rope,
                            const at::Tensor& mask) const {
  const int64_t batch = query.size(0);
  const int64_t nq = query.size(1);
  const int64_t nk = key.size(1);
  const at::Tensor w = in_proj_weight_;
  const at::Tensor b = in_proj_bias_;
  auto heads = [&](const at::Tensor& x, int64_t n) {
    return x.reshape({batch, n, heads_, dim_ / heads_}).transpose(1, 2);
  };
  at::Tensor q, k, v;
  if (query.is_same(key) && key.is_same(value)) {
    // One packed projection, split into q, k, v (the reference's order).
    const std::vector<at::Tensor> qkv = LinearMap(query, w, b).chunk(3, -1);
    q = heads(qkv[0], nq);
    k = heads(qkv[1], nk);
    v = heads(qkv[2], nk);
  } else {
    const std::vector<at::Tensor> ws = w.chunk(3, 0);
    const std::vector<at::Tensor> bs = b.chunk(3, 0);
    q = heads(LinearMap(query, ws[0], bs[0]), nq);
    k = heads(LinearMap(key, ws[1], bs[1]), nk);
    v = heads(LinearMap(value, ws[2], bs[2]), nk);
  }
  if (rope.defined()) {
    const at::Tensor angles = rope.unsqueeze(1);  // (1, 1, N, head_dim)
    q = ApplyRope(q, angles);
    k = ApplyRope(k, angles);
  }
  const at::Tensor out = mask.defined() ? MaskedScaledDotProductAttention(
                                              q, k, v, mask.to(v.scalar_type()))
                                        : ScaledDotProductAttention(q, k, v);
  return out_proj_(out.transpose(1, 2).reshape({batch, nq, dim_}));
}

at::Tensor PeMlp(const Linear& c_fc,
                 const Linear& c_proj,
                 const at::Tensor& x) {
  return c_proj(at::gelu(c_fc(x)));
}

PeBlock::PeBlock(const Scope& scope,
                 int64_t dim,
                 int64_t heads,
                 double mlp_ratio,
                 double eps)
    : attn_(scope / "attn", dim, heads),
      ln_1_(scope / "ln_1", dim, eps),
      ln_2_(scope / "ln_2", dim, eps),
      c_fc_(scope / "mlp" / "c_fc", dim, MlpWidth(dim, mlp_ratio)),
      c_proj_(scope / "mlp" / "c_proj", MlpWidth(dim, mlp_ratio), dim) {}

at::Tensor PeBlock::operator()(const at::Tensor& x,
                               const at::Tensor& rope,
                               const at::Tensor& mask) const {
  const at::Tensor normed = ln_1_(x);
  const at::Tensor out = x + attn_(normed, normed, rope, mask).to(at::kFloat);
  return out + PeMlp(c_fc_, c_proj_, ln_2_(out)).to(at::kFloat);
}

at::Tensor PeRopeAngles(int64_t head_dim,
                        int64_t grid_h,
                        int64_t grid_w,
                        bool cls_token,
                        double theta,
                        const at::TensorOptions& options) {
  // RotaryEmbedding(dim = head_dim / 2): theta^(-2j / dim) for j < dim / 2,
  // computed in float32 with the reference's op sequence.
  const int64_t dim = head_dim / 2;
  const at::Tensor exponents =
      at::arange(0, dim, 2, options.dtype(at::kLong)).to(at::kFloat) / dim;
  const at::Tensor inv_freq = at::pow(theta, exponents).reciprocal();
  const int64_t offset = cls_token ? 1 : 0;
  auto axis = [&](int64_t n) {
    const at::Tensor positions =
        (at::arange(n, options.dtype(at::kLong)) + offset).to(at::kFloat);
    // Outer product, each frequency repeated for its pair.
    return at::einsum("i,j->ij", {positions, inv_freq})
        .repeat_interleave(2, -1);
  };
  const at::Tensor y = axis(grid_h).unsqueeze(1).expand({grid_h, grid_w, dim});
  const at::Tensor x = axis(grid_w).unsqueeze(0).expand({grid_h, grid_w, dim});
  at::Tensor angles = at::cat({x, y}, -1).reshape({grid_h * grid_w, head_dim});
  if (cls_token) {
    angles = at::cat({at::zeros({1, head_dim}, angles.options()), angles}, 0);
  }
  return angles.unsqueeze(0);
}

PeVisionTower::Own::Own(const Scope& scope, const PeVisionConfig& config) {
  const int64_t width = config.width;
  const int64_t grid = config.grid_size();
  if (config.use_cls_token)
    scope.Add("class_embedding", {width}, &class_embedding);
  scope.Add("positional_embedding",
            {(config.use_cls_token ? 1 : 0) + grid * grid, width},
            &positional_embedding);
  scope.Add("proj", {width, config.output_dim}, &proj);
}

PeVisionTower::Pool::Pool(const Scope& scope, const PeVisionConfig& config)
    // The probe is the module's own parameter: declared first.
    : attn((scope.Add("probe", {1, 1, config.width}, &probe), scope / "attn"),
           config.width,
           config.attn_pooler_heads),
      layernorm(scope / "layernorm", config.width, config.layer_norm_eps),
      c_fc(scope / "mlp" / "c_fc", config.width, MlpWidth(config.width, 4.0)),
      c_proj(
          scope / "mlp" / "c_proj", MlpWidth(config.width, 4.0), config.width) {
}

PeVisionTower::PeVisionTower(const Scope& scope, const PeVisionConfig& config)
    : config_(config),
      own_(scope, config),
      conv1_(scope / "conv1",
             3,
             config.width,
             config.patch_size,
             config.patch_size,
             0,
             /*bias=*/false),
      ln_pre_(scope / "ln_pre", config.width, config.layer_norm_eps),
      ln_post_(scope / "ln_post", config.width, config.layer_norm_eps),
      blocks_(MakeBlocks(scope / "transformer",
                         config.layers,
                         config.width,
                         config.heads,
                         config.mlp_ratio,
                         config.layer_norm_eps)),
      pool_(std::make_unique<Pool>(scope / "attn_pool", config)) {}

at::Tensor PeVisionTower::PositionalEmbedding(int64_t grid_h,
                                              int64_t grid_w) const {
  const at::Tensor& table = own_.positional_embedding;
  const int64_t grid = config_.grid_size();
  if (grid_h == grid && grid_w == grid) return table.unsqueeze(0);
  const int64_t cls = config_.use_cls_token ? 1 : 0;
  const int64_t width = config_.width;
  const at::Tensor patches = table.narrow(0, cls, grid * grid)
                                 .reshape({1, grid, grid, width})
                                 .permute({0, 3, 1, 2})
                                 .contiguous();
  const at::Tensor resized =
      at::upsample_bilinear2d(patches, {grid_h, grid_w}, false);
  at::Tensor out = resized.permute({0, 2, 3, 1}).reshape({-1, width});
  if (cls) out = at::cat({table.narrow(0, 0, 1), out}, 0);
  return out.unsqueeze(0);
}

at::Tensor PeVisionTower::operator()(const at::Tensor& images,
                                     PeVisionDebug* debug) const {
  const int64_t batch = images.size(0);
  const int64_t patch = config_.patch_size;
  VGGT_SLAM_CHECK(images.size(2) % patch == 0 && images.size(3) % patch == 0,
                  "image size " << images.sizes()
                                << " is not a multiple of the patch size");
  const int64_t grid_h = images.size(2) / patch;
  const int64_t grid_w = images.size(3) / patch;
  const int64_t width = config_.width;
  at::Tensor x = conv1_(images)
                     .to(at::kFloat)
                     .permute({0, 2, 3, 1})
                     .reshape({batch, -1, width});
  if (debug) debug->patch_embed = x;
  if (config_.use_cls_token) {
    x = at::cat(
        {own_.class_embedding.view({1, 1, -1}).expand({batch, -1, -1}), x}, 1);
  }
  const at::Tensor pos = PositionalEmbedding(grid_h, grid_w);
  if (debug) debug->pos_embed = pos;
  x = ln_pre_(x + pos);
  const at::Tensor rope = PeRopeAngles(width / config_.heads,
                                       grid_h,
                                       grid_w,
                                       config_.use_cls_token,
                                       config_.rope_theta,
                                       x.options());
  for (size_t i = 0; i < blocks_.size(); ++i) {
    x = (*blocks_[i])(x, rope, {});
    if (debug && i == 0) debug->block0_out = x;
  }
  x = ln_post_(x);
  // AttentionPooling: the probe attends to every token, then a residual MLP.
  const Pool& pool = *pool_;
  const at::Tensor probe = pool.probe.to(at::kFloat).expand({batch, -1, -1});
  at::Tensor pooled = pool.attn(probe, x, {}, {}).to(at::kFloat);
  pooled = pooled +
           PeMlp(pool.c_fc, pool.c_proj, pool.layernorm(pooled)).to(at::kFloat);
  pooled = pooled.squeeze(1);
  if (debug) debug->pooled = pooled;
  return at::matmul(pooled, own_.proj);
}

std::vector<std::string> PeCoreModel::TextPrefixes() {
  return {"positional_embedding",
          "text_projection",
          "token_embedding.",
          "transformer.",
          "ln_final."};
}

PeCoreModel::PeCoreModel(const PeCoreConfig& config) : config_(config) {
  std::string why;
  VGGT_SLAM_CHECK(config.Check(&why), "invalid PE-Core config: " << why);
  const PeTextConfig& t = config.text;
  const Scope root(&params_, "");
  root.Add("positional_embedding",
           {t.context_length, t.width},
           &positional_embedding_);
  root.Add("text_projection", {t.width, t.output_dim}, &text_projection_);
  root.Add("logit_scale", {}, &logit_scale_);
  (root / "token_embedding")
      .Add("weight", {t.vocab_size, t.width}, &token_embedding_);
  text_blocks_ = MakeBlocks(root / "transformer",
                            t.layers,
                            t.width,
                            t.heads,
                            t.mlp_ratio,
                            t.layer_norm_eps);
  ln_final_ =
      std::make_unique<LayerNorm>(root / "ln_final", t.width, t.layer_norm_eps);
  vision_ = std::make_unique<PeVisionTower>(root / "visual", config.vision);
}

at::Tensor PeCoreModel::EncodeImages(const at::Tensor& images) const {
  return PeL2Normalize((*vision_)(images));
}

at::Tensor PeCoreModel::TextFeatures(const at::Tensor& tokens) const {
  VGGT_SLAM_CHECK(tokens.size(0) > 0, "no token rows");
  VGGT_SLAM_CHECK(tokens.size(1) <= config_.text.context_length,
                  tokens.size(1) << " tokens exceed the context length");
  // The end token has the largest id of each row (argmax pooling). Under the
  // causal mask no position attends to a later one, so the positions after
  // the batch's last end token cannot change the pooled rows: the blocks run
  // on the first (last end + 1) positions only ("backpack" runs 3 of 32).
  const at::Tensor eot = tokens.argmax(-1);
  const int64_t length = eot.max().item<int64_t>() + 1;
  at::Tensor x = at::embedding(token_embedding_, tokens.narrow(1, 0, length))
                     .to(at::kFloat) +
                 positional_embedding_.narrow(0, 0, length).to(at::kFloat);
  // build_causal_mask: -inf above the diagonal.
  const at::Tensor mask =
      at::full({length, length}, -INFINITY, x.options()).triu(1);
  for (const auto& block : text_blocks_) x = (*block)(x, {}, mask);
  // ln_final acts per position: normalise the pooled rows only.
  const at::Tensor pooled =
      x.gather(1, eot.view({-1, 1, 1}).expand({-1, 1, x.size(2)})).squeeze(1);
  return at::matmul((*ln_final_)(pooled), text_projection_.to(at::kFloat));
}

at::Tensor PeCoreModel::EncodeTokens(const at::Tensor& tokens) const {
  return PeL2Normalize(TextFeatures(tokens));
}

at::Tensor PeL2Normalize(const at::Tensor& x) {
  return x / x.norm(2, -1, /*keepdim=*/true).clamp_min(1e-12);
}

PlacementFn PeCorePlacement(at::ScalarType compute, at::Device device) {
  return [compute, device](const ParamSlot& slot) {
    return Placement{slot.low_precision_ok ? compute : at::kFloat, device};
  };
}

}  // namespace vggt_slam::nn
