// The PE-Core CLIP network (facebookresearch/perception_models,
// core/vision_encoder/pe.py: CLIP = TextTransformer + "visual."
// VisionTransformer) in ATen. Internal to src/nn; the public interface is
// vggt_slam/nn/pe_core.h. Parameter names and order are the reference's
// state_dict().
#pragma once

#include <memory>
#include <vector>

#include "layers.h"
#include "vggt_slam/nn/pe_core_config.h"
#include "weights.h"

namespace vggt_slam::nn {

// nn.MultiheadAttention's parameters (in_proj_weight/bias packing q, k, v;
// out_proj), used for self-attention and for the pooling probe.
class PeAttention : public Module {
 public:
  PeAttention(const Scope& scope, int64_t dim, int64_t heads);
  // query (B, Nq, dim) attends to memory (B, Nk, dim). `rope` (1, N, head_dim)
  // angles rotate q and k (self-attention only); `mask` is an additive
  // (Nq, Nk) float mask. Either may be undefined.
  at::Tensor operator()(const at::Tensor& query,
                        const at::Tensor& memory,
                        const at::Tensor& rope,
                        const at::Tensor& mask) const;
  // nn.MultiheadAttention's three inputs (B, N, dim), batch first, no RoPE;
  // `mask` additive and broadcast to (B, heads, Nq, Nk), or undefined.
  at::Tensor Attend(const at::Tensor& query,
                    const at::Tensor& key,
                    const at::Tensor& value,
                    const at::Tensor& mask) const;

 private:
  at::Tensor Run(const at::Tensor& query,
                 const at::Tensor& key,
                 const at::Tensor& value,
                 const at::Tensor& rope,
                 const at::Tensor& mask) const;
  int64_t dim_, heads_;
  at::Tensor in_proj_weight_, in_proj_bias_;
  Linear out_proj_;
};

// ResidualAttentionBlock without LayerScale: x + attn(ln_1(x)), then
// x + mlp(ln_2(x)) with an exact-GELU c_fc/c_proj MLP.
class PeBlock : public Module {
 public:
  PeBlock(const Scope& scope,
          int64_t dim,
          int64_t heads,
          double mlp_ratio,
          double eps);
  at::Tensor operator()(const at::Tensor& x,
                        const at::Tensor& rope,
                        const at::Tensor& mask) const;

 private:
  PeAttention attn_;
  LayerNorm ln_1_, ln_2_;
  Linear c_fc_, c_proj_;
};

// c_fc -> GELU -> c_proj, as in the blocks and the pooling head.
at::Tensor PeMlp(const Linear& c_fc, const Linear& c_proj, const at::Tensor& x);

// The RoPE angles of PE's Rope2D for a grid_h x grid_w patch grid,
// (1, [1 +] h*w, head_dim) float32: per token [x angles, y angles], each
// pair-interleaved (f0, f0, f1, f1, ...), positions counted from 1 and the
// class token at angle 0 when there is one.
at::Tensor PeRopeAngles(int64_t head_dim,
                        int64_t grid_h,
                        int64_t grid_w,
                        bool cls_token,
                        double theta,
                        const at::TensorOptions& options);

// Intermediate tensors of the image tower, for the parity tests.
struct PeVisionDebug {
  at::Tensor patch_embed;  // (B, h*w, width) after conv1
  at::Tensor pos_embed;    // (1, [1 +] h*w, width), resampled to the grid
  at::Tensor block0_out;   // after the first block
  at::Tensor pooled;       // (B, width) after attention pooling
};

class PeVisionTower : public Module {
 public:
  PeVisionTower(const Scope& scope, const PeVisionConfig& config);
  // images: (B, 3, H, W) normalised to [-1, 1], H and W multiples of the patch
  // size -> (B, output_dim), not normalised.
  at::Tensor operator()(const at::Tensor& images,
                        PeVisionDebug* debug = nullptr) const;
  // positional_embedding for a grid_h x grid_w grid: the table itself for
  // the training grid, else its patch part resized bilinearly
  // (align_corners=False, no antialiasing), the class row kept.
  at::Tensor PositionalEmbedding(int64_t grid_h, int64_t grid_w) const;

 private:
  // The tower's own parameters, declared before its children as
  // state_dict() lists them.
  struct Own : public Module {
    Own(const Scope& scope, const PeVisionConfig& config);
    at::Tensor class_embedding, positional_embedding, proj;
  };
  PeVisionConfig config_;
  Own own_;
  Conv2d conv1_;
  LayerNorm ln_pre_, ln_post_;
  std::vector<std::unique_ptr<PeBlock>> blocks_;
  // AttentionPooling: probe, attn, layernorm, mlp.
  struct Pool : public Module {
    Pool(const Scope& scope, const PeVisionConfig& config);
    at::Tensor probe;
    PeAttention attn;
    LayerNorm layernorm;
    Linear c_fc, c_proj;
  };
  std::unique_ptr<Pool> pool_;
};

// The text tower's own parameters come first in the reference (CLIP
// subclasses TextTransformer), then logit_scale, then the children.
class PeCoreModel {
 public:
  explicit PeCoreModel(const PeCoreConfig& config);
  PeCoreModel(const PeCoreModel&) = delete;
  PeCoreModel& operator=(const PeCoreModel&) = delete;

  const ParamList& params() const { return params_; }
  const PeCoreConfig& config() const { return config_; }
  const PeVisionTower& vision() const { return *vision_; }

  // (B, 3, H, W) in [-1, 1] -> (B, D) L2-normalised.
  at::Tensor EncodeImages(const at::Tensor& images) const;
  // (B, L) int64 token ids, B >= 1, L <= context_length -> (B, D)
  // L2-normalised, pooled at each row's largest id (the end token). The
  // blocks run only up to the batch's last end token (the causal mask makes
  // the later positions irrelevant).
  at::Tensor EncodeTokens(const at::Tensor& tokens) const;
  // The text tower before normalisation, for the parity tests.
  at::Tensor TextFeatures(const at::Tensor& tokens) const;

  // State-dict prefixes of each tower (for loading one tower only).
  static std::vector<std::string> TextPrefixes();
  static std::vector<std::string> VisionPrefixes() { return {"visual."}; }

 private:
  PeCoreConfig config_;
  ParamList params_;
  at::Tensor positional_embedding_, text_projection_, logit_scale_;
  at::Tensor token_embedding_;
  std::vector<std::unique_ptr<PeBlock>> text_blocks_;
  std::unique_ptr<LayerNorm> ln_final_;
  std::unique_ptr<PeVisionTower> vision_;
};

// F.normalize(x, dim=-1).
at::Tensor PeL2Normalize(const at::Tensor& x);

// Where PE-Core's parameters live: Linear/Conv weights (the in_proj
// matrices included) in `compute`, everything else float32.
PlacementFn PeCorePlacement(at::ScalarType compute, at::Device device);

}  // namespace vggt_slam::nn
