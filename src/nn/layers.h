// Building blocks of the transformers in src/nn, written against ATen's
// functional ops rather than torch::nn so that
//  * a module tree can be declared without allocating anything (parameter
//    names and shapes only: checking the 1.2 B-parameter VGGT-1B tree costs
//    nothing), and
//  * parameters can be views into a memory-mapped checkpoint (zero copy).
//
// Parameter names follow the reference PyTorch modules exactly, in
// state_dict() order, so that checkpoints load by name.
//
// Precision policy (what torch.autocast does for the reference): weights of
// Linear/Conv layers may be stored in a low-precision dtype and the matmuls
// then run in it; LayerNorm, LayerScale and the learned tokens stay float32,
// so the residual stream and all normalisations are float32.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "torch_compat.h"

namespace vggt_slam::nn {

// One parameter of a module tree.
struct ParamSlot {
  std::string name;            // full state_dict key
  std::vector<int64_t> shape;  // expected shape
  // Weights and biases of Linear/Conv layers: may be held in the compute
  // dtype. Everything else is always float32.
  bool low_precision_ok = false;
  at::Tensor* tensor = nullptr;  // filled when the weights are materialised
};

// The flat list of parameters of a module tree, in declaration order.
using ParamList = std::vector<ParamSlot>;

// A name prefix into a ParamList, handed to module constructors.
class Scope {
 public:
  Scope(ParamList* list, std::string prefix)
      : list_(list), prefix_(std::move(prefix)) {}

  // The scope of a child module: prefix + name + ".".
  Scope operator/(const std::string& child) const {
    return Scope(list_, prefix_ + child + ".");
  }
  void Add(const std::string& name,
           std::vector<int64_t> shape,
           at::Tensor* slot,
           bool low_precision_ok = false) const;
  const std::string& prefix() const { return prefix_; }

 private:
  ParamList* list_;
  std::string prefix_;
};

// Modules hold pointers to their own members in the ParamList, so they are
// neither copyable nor movable; containers hold them by unique_ptr.
class Module {
 public:
  Module() = default;
  Module(const Module&) = delete;
  Module& operator=(const Module&) = delete;
};

// `x` in `like`'s dtype (itself when it already is).
at::Tensor CastTo(const at::Tensor& x, const at::Tensor& like);

// at::linear(x, weight, bias) in the weight's dtype (x is cast if needed).
// On the CPU in float32, inputs of at most kFewRowsLinear rows (a text
// query's tokens) take the product as weight * x^T of row-major rows,
// zero-padded to a row count MKL's few-column kernel runs fast (layers.cc):
// MKL runs x * W^T on one thread for so few rows and splits weight * x^T
// over the threads (benchmarks/README.md: PE-Core-L14's text tower for
// "backpack" at 2 threads 0.13 -> 0.07 s, at 1 thread 0.19-0.21 -> 0.13 s).
// Same values up to float rounding.
constexpr int64_t kFewRowsLinear = 64;
at::Tensor LinearMap(const at::Tensor& x,
                     const at::Tensor& weight,
                     const at::Tensor& bias);

class Linear : public Module {
 public:
  Linear(const Scope& scope, int64_t in, int64_t out, bool bias = true);
  // Runs in the weight's dtype (the input is cast if needed).
  at::Tensor operator()(const at::Tensor& x) const;

  at::Tensor weight, bias;
};

class LayerNorm : public Module {
 public:
  LayerNorm(const Scope& scope, int64_t dim, double eps, bool affine = true);
  // Always float32 (the input is cast if needed).
  at::Tensor operator()(const at::Tensor& x) const;

  at::Tensor weight, bias;

 private:
  int64_t dim_;
  double eps_;
};

class Conv2d : public Module {
 public:
  Conv2d(const Scope& scope,
         int64_t in,
         int64_t out,
         int64_t kernel,
         int64_t stride = 1,
         int64_t padding = 0,
         bool bias = true);
  at::Tensor operator()(const at::Tensor& x) const;

  at::Tensor weight, bias;

 private:
  int64_t stride_, padding_;
};

class ConvTranspose2d : public Module {
 public:
  // Kernel size equal to the stride, no padding (the DPT upsamplers).
  ConvTranspose2d(const Scope& scope, int64_t channels, int64_t factor);
  at::Tensor operator()(const at::Tensor& x) const;

  at::Tensor weight, bias;

 private:
  int64_t factor_;
};

// Per-channel scale of a residual branch (DINOv2's LayerScale).
class LayerScale : public Module {
 public:
  LayerScale(const Scope& scope, int64_t dim);
  at::Tensor operator()(const at::Tensor& x) const { return x * gamma; }

  at::Tensor gamma;
};

// fc1 -> exact (erf) GELU -> fc2.
class Mlp : public Module {
 public:
  Mlp(const Scope& scope, int64_t in, int64_t hidden, int64_t out);
  at::Tensor operator()(const at::Tensor& x) const;

 private:
  Linear fc1_, fc2_;
};

// 2-D rotary position embedding (non-interleaved "rotate half" layout): the
// first half of each head's channels rotate with the y position, the second
// half with x, with frequencies base^(-2j/d) per half of size d.
class Rope2d {
 public:
  explicit Rope2d(double base) : base_(base) {}
  // tokens: (batch, heads, N, head_dim); positions: (batch, N, 2) int64
  // (y, x).
  at::Tensor operator()(const at::Tensor& tokens,
                        const at::Tensor& positions) const;

 private:
  at::Tensor Rotate1d(const at::Tensor& tokens,
                      const at::Tensor& positions_1d,
                      const at::Tensor& cos,
                      const at::Tensor& sin) const;
  double base_;
};

// q and k of one attention call exactly as they enter the product, float32.
struct AttentionCapture {
  at::Tensor q, k, v;  // (batch, heads, N, head_dim)
};

struct AttentionOptions {
  int64_t dim = 0;
  int64_t num_heads = 1;
  bool qk_norm = false;
  double norm_eps = 1e-5;  // of q_norm / k_norm
};

class Attention : public Module {
 public:
  Attention(const Scope& scope,
            const AttentionOptions& options,
            const Rope2d* rope);
  // x: (batch, N, dim); positions as for Rope2d (ignored without RoPE).
  at::Tensor operator()(const at::Tensor& x,
                        const at::Tensor& positions,
                        AttentionCapture* capture) const;

 private:
  AttentionOptions options_;
  const Rope2d* rope_;
  Linear qkv_;
  std::unique_ptr<LayerNorm> q_norm_, k_norm_;
  Linear proj_;
};

struct BlockOptions {
  AttentionOptions attention;
  double mlp_ratio = 4.0;
  double norm_eps = 1e-5;   // norm1 / norm2
  bool layer_scale = true;  // ls1 / ls2
};

// Pre-norm transformer block: x + ls1(attn(norm1(x))), then
// x + ls2(mlp(norm2(x))).
class Block : public Module {
 public:
  Block(const Scope& scope, const BlockOptions& options, const Rope2d* rope);
  at::Tensor operator()(const at::Tensor& x,
                        const at::Tensor& positions = {},
                        AttentionCapture* capture = nullptr) const;

 private:
  LayerNorm norm1_;
  Attention attn_;
  std::unique_ptr<LayerScale> ls1_;  // null without layer scale
  LayerNorm norm2_;
  Mlp mlp_;
  std::unique_ptr<LayerScale> ls2_;
};

}  // namespace vggt_slam::nn
