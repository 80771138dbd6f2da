#include "layers.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif


#include <atomic>

#include "vggt_slam/util/logging.h"

namespace vggt_slam::nn {

void WarnExplicitAttentionOnce() {
  static std::atomic<bool> warned{false};
  if (!warned.exchange(true)) {
    LogWarning("libtorch " TORCH_VERSION
               " has no scaled_dot_product_attention; using the explicit, "
               "query-chunked attention (slower, same result)");
  }
}

void KeepTensorBuffersOnHeap() {
#if defined(__GLIBC__)
  static std::atomic<bool> done{false};
  if (!done.exchange(true)) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
#endif
}

void Scope::Add(const std::string& name,
                std::vector<int64_t> shape,
                at::Tensor* slot,
                bool low_precision_ok) const {
  list_->push_back({prefix_ + name, std::move(shape), low_precision_ok, slot});
}

at::Tensor CastTo(const at::Tensor& x, const at::Tensor& like) {
  return x.scalar_type() == like.scalar_type() ? x : x.to(like.scalar_type());
}

namespace {

// Column counts of weight * x^T for which MKL's SGEMM is fast. Measured on
// the 96 products of PE-Core-L14's text tower, 2 threads, AMD Zen: 3 columns
// 0.081 s and 4 columns 0.063 s; 9-15 columns 0.12-0.25 s and 16 columns
// 0.11 s; 17-31 0.16-0.32 s and 32 0.17 s. Padding to them costs the padded
// columns' flops, which is less than the slow kernels lose.
int64_t PaddedRows(int64_t rows) {
  if (rows == 3) return 4;
  if (rows <= 8) return rows;
  return (rows + 15) / 16 * 16;
}

}  // namespace

at::Tensor LinearMap(const at::Tensor& x,
                     const at::Tensor& weight,
                     const at::Tensor& bias) {
  const at::Tensor input = CastTo(x, weight);
  const int64_t features = input.size(-1);
  const int64_t rows = features > 0 ? input.numel() / features : 0;
  if (!input.is_cpu() || input.scalar_type() != at::kFloat || rows == 0 ||
      rows > kFewRowsLinear) {
    return at::linear(input, weight, bias);
  }
  // x as row-major rows, zero-padded to a column count MKL's few-column
  // SGEMM handles well, and the product as row-major rows again. Given x^T
  // row-major instead (x laid out as the transposed product an earlier
  // LinearMap returns, which the elementwise ops after it keep), MKL took
  // 2.5x longer for 3 rows.
  const int64_t padded = PaddedRows(rows);
  at::Tensor x_rows = input.reshape({rows, features});
  x_rows = padded == rows
               ? x_rows.contiguous()
               : at::constant_pad_nd(x_rows, {0, 0, 0, padded - rows});
  at::Tensor out =
      at::matmul(weight, x_rows.t()).t().narrow(0, 0, rows).contiguous();
  if (bias.defined()) out = out + bias;
  std::vector<int64_t> shape = input.sizes().vec();
  shape.back() = weight.size(0);
  return out.reshape(shape);
}

Linear::Linear(const Scope& scope, int64_t in, int64_t out, bool has_bias) {
  scope.Add("weight", {out, in}, &weight, true);
  if (has_bias) scope.Add("bias", {out}, &bias, true);
}

at::Tensor Linear::operator()(const at::Tensor& x) const {
  return LinearMap(x, weight, bias);
}

LayerNorm::LayerNorm(const Scope& scope, int64_t dim, double eps, bool affine)
    : dim_(dim), eps_(eps) {
  if (affine) {
    scope.Add("weight", {dim}, &weight);
    scope.Add("bias", {dim}, &bias);
  }
}

at::Tensor LayerNorm::operator()(const at::Tensor& x) const {
  const at::Tensor input = x.scalar_type() == at::kFloat ? x : x.to(at::kFloat);
  return at::layer_norm(input, {dim_}, weight, bias, eps_);
}

Conv2d::Conv2d(const Scope& scope,
               int64_t in,
               int64_t out,
               int64_t kernel,
               int64_t stride,
               int64_t padding,
               bool has_bias)
    : stride_(stride), padding_(padding) {
  scope.Add("weight", {out, in, kernel, kernel}, &weight, true);
  if (has_bias) scope.Add("bias", {out}, &bias, true);
}

at::Tensor Conv2d::operator()(const at::Tensor& x) const {
  return at::conv2d(CastTo(x, weight), weight, bias, stride_, padding_);
}

ConvTranspose2d::ConvTranspose2d(const Scope& scope,
                                 int64_t channels,
                                 int64_t factor)
    : factor_(factor) {
  scope.Add("weight", {channels, channels, factor, factor}, &weight, true);
  scope.Add("bias", {channels}, &bias, true);
}

at::Tensor ConvTranspose2d::operator()(const at::Tensor& x) const {
  return at::conv_transpose2d(CastTo(x, weight), weight, bias, factor_);
}

LayerScale::LayerScale(const Scope& scope, int64_t dim) {
  scope.Add("gamma", {dim}, &gamma);
}

Mlp::Mlp(const Scope& scope, int64_t in, int64_t hidden, int64_t out)
    : fc1_(scope / "fc1", in, hidden), fc2_(scope / "fc2", hidden, out) {}

at::Tensor Mlp::operator()(const at::Tensor& x) const {
  return fc2_(at::gelu(fc1_(x)));
}

at::Tensor Rope2d::Rotate1d(const at::Tensor& tokens,
                            const at::Tensor& positions_1d,
                            const at::Tensor& cos,
                            const at::Tensor& sin) const {
  const int64_t half = tokens.size(-1) / 2;
  const at::Tensor rotated =
      at::cat({-tokens.narrow(-1, half, half), tokens.narrow(-1, 0, half)}, -1);
  return tokens * at::embedding(cos, positions_1d).unsqueeze(1) +
         rotated * at::embedding(sin, positions_1d).unsqueeze(1);
}

at::Tensor Rope2d::operator()(const at::Tensor& tokens,
                              const at::Tensor& positions) const {
  const int64_t dim = tokens.size(-1) / 2;
  const int64_t num_positions = positions.max().item<int64_t>() + 1;
  // Same op sequence as the reference, so the float32 tables are identical.
  const at::Tensor exponents =
      at::arange(0, dim, 2, positions.options()).to(at::kFloat) / dim;
  const at::Tensor inv_freq = at::pow(base_, exponents).reciprocal();
  const at::Tensor steps = at::arange(num_positions, inv_freq.options());
  at::Tensor angles =
      at::einsum("i,j->ij", {steps, inv_freq}).to(tokens.scalar_type());
  angles = at::cat({angles, angles}, -1);
  const at::Tensor cos = angles.cos();
  const at::Tensor sin = angles.sin();
  const std::vector<at::Tensor> halves = tokens.chunk(2, -1);
  const at::Tensor y = Rotate1d(halves[0], positions.select(-1, 0), cos, sin);
  const at::Tensor x = Rotate1d(halves[1], positions.select(-1, 1), cos, sin);
  return at::cat({y, x}, -1);
}

namespace {
std::unique_ptr<LayerNorm> MakeQkNorm(const Scope& scope,
                                      const AttentionOptions& options) {
  if (!options.qk_norm) return nullptr;
  return std::make_unique<LayerNorm>(
      scope, options.dim / options.num_heads, options.norm_eps);
}
std::unique_ptr<LayerScale> MakeLayerScale(const Scope& scope,
                                           int64_t dim,
                                           bool enabled) {
  return enabled ? std::make_unique<LayerScale>(scope, dim) : nullptr;
}
}  // namespace

Attention::Attention(const Scope& scope,
                     const AttentionOptions& options,
                     const Rope2d* rope)
    : options_(options),
      rope_(rope),
      qkv_(scope / "qkv", options.dim, 3 * options.dim),
      q_norm_(MakeQkNorm(scope / "q_norm", options)),
      k_norm_(MakeQkNorm(scope / "k_norm", options)),
      proj_(scope / "proj", options.dim, options.dim) {}

at::Tensor Attention::operator()(const at::Tensor& x,
                                 const at::Tensor& positions,
                                 AttentionCapture* capture) const {
  const int64_t batch = x.size(0);
  const int64_t num_tokens = x.size(1);
  const int64_t dim = x.size(2);
  const int64_t heads = options_.num_heads;
  const std::vector<at::Tensor> qkv =
      qkv_(x)
          .reshape({batch, num_tokens, 3, heads, dim / heads})
          .permute({2, 0, 3, 1, 4})
          .unbind(0);
  at::Tensor q = qkv[0], k = qkv[1], v = qkv[2];
  if (q_norm_) {
    q = (*q_norm_)(q);
    k = (*k_norm_)(k);
  }
  if (rope_ && positions.defined()) {
    q = (*rope_)(q, positions);
    k = (*rope_)(k, positions);
  }
  if (capture) {
    capture->q = q.to(at::kFloat);
    capture->k = k.to(at::kFloat);
    capture->v = v.to(at::kFloat);
  }
  // The norms and RoPE run in float32; the product runs in v's dtype.
  const at::Tensor out =
      ScaledDotProductAttention(CastTo(q, v), CastTo(k, v), v);
  return proj_(out.transpose(1, 2).reshape({batch, num_tokens, dim}));
}

Block::Block(const Scope& scope,
             const BlockOptions& options,
             const Rope2d* rope)
    : norm1_(scope / "norm1", options.attention.dim, options.norm_eps),
      attn_(scope / "attn", options.attention, rope),
      ls1_(MakeLayerScale(
          scope / "ls1", options.attention.dim, options.layer_scale)),
      norm2_(scope / "norm2", options.attention.dim, options.norm_eps),
      mlp_(scope / "mlp",
           options.attention.dim,
           static_cast<int64_t>(options.attention.dim * options.mlp_ratio),
           options.attention.dim),
      ls2_(MakeLayerScale(
          scope / "ls2", options.attention.dim, options.layer_scale)) {}

at::Tensor Block::operator()(const at::Tensor& x,
                             const at::Tensor& positions,
                             AttentionCapture* capture) const {
  at::Tensor branch = attn_(norm1_(x), positions, capture);
  at::Tensor out = x + (ls1_ ? (*ls1_)(branch) : branch);
  branch = mlp_(norm2_(out));
  return out + (ls2_ ? (*ls2_)(branch) : branch);
}

}  // namespace vggt_slam::nn
