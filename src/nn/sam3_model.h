// SAM 3's image detector (facebookresearch/sam3, sam3/model: vitdet.py,
// necks.py, text_encoder_ve.py, position_encoding.py) in ATen. Internal to
// src/nn. Parameter names are sam3.pt's ("detector." + the Sam3Image
// state_dict key).
#pragma once

#include <memory>
#include <vector>

#include "layers.h"
#include "pe_core_model.h"
#include "vggt_slam/nn/sam3_config.h"
#include "weights.h"

namespace vggt_slam::nn {

// The RoPE table of one ViT attention (vitdet.py compute_axial_cis) for a
// side x side token grid, complex64 (side * side, head_dim / 2): the first
// quarter of each head's channel pairs turn with x * scale, the second with
// y * scale, positions counted from 0.
at::Tensor Sam3AxialRope(int64_t head_dim,
                         int64_t side,
                         double scale,
                         double theta);

// vitdet.py Attention with 2-D RoPE (no relative positions): qkv, proj.
class Sam3VitAttention : public Module {
 public:
  Sam3VitAttention(const Scope& scope, int64_t dim, int64_t heads);
  // x: (B, H, W, dim); rope: the (H * W, head_dim / 2) complex table.
  at::Tensor operator()(const at::Tensor& x, const at::Tensor& rope) const;

 private:
  int64_t dim_, heads_;
  Linear qkv_, proj_;
};

// vitdet.py Block: pre-norm attention, over non-overlapping windows (zero
// padded to whole windows) when windowed, then a GELU MLP.
class Sam3VitBlock : public Module {
 public:
  Sam3VitBlock(const Scope& scope,
               const Sam3VisionConfig& config,
               int window_size);
  at::Tensor operator()(const at::Tensor& x, const at::Tensor& rope) const;
  int window_size() const { return window_size_; }

 private:
  int window_size_;  // 0: global
  LayerNorm norm1_;
  Sam3VitAttention attn_;
  LayerNorm norm2_;
  Mlp mlp_;
};

class Sam3Vit : public Module {
 public:
  Sam3Vit(const Scope& scope, const Sam3VisionConfig& config);
  // (B, 3, S, S) normalised to [-1, 1], S = image_size -> (B, width, g, g).
  at::Tensor operator()(const at::Tensor& images) const;
  // pos_embed without its class row, tiled over a grid x grid patch grid:
  // (1, grid, grid, width).
  at::Tensor TiledPositions(int64_t grid) const;

 private:
  Sam3VisionConfig config_;
  at::Tensor pos_embed_;
  Conv2d patch_embed_;
  std::vector<std::unique_ptr<Sam3VitBlock>> blocks_;
  LayerNorm ln_pre_;
  at::Tensor window_rope_, global_rope_;  // computed once, complex64
};

// A transposed convolution with kernel = stride = 2 from `in` to `out`
// channels (the neck's upsamplers; layers.h's keeps the channel count).
class Sam3Upsample : public Module {
 public:
  Sam3Upsample(const Scope& scope, int64_t in, int64_t out);
  at::Tensor operator()(const at::Tensor& x) const;

  at::Tensor weight, bias;
};

// Sam3DualViTDetNeck without the SAM 2 branch: a simple feature pyramid at
// 4x, 2x and 1x the patch grid (the 0.5x level's parameters exist, but the
// detector drops its output: SAM3VLBackbone's scalp=1).
class Sam3Neck : public Module {
 public:
  Sam3Neck(const Scope& scope, int64_t vit_width, int64_t d_model);
  // (B, vit_width, g, g) -> levels at 4g, 2g and g, each (B, d_model, ., .).
  std::vector<at::Tensor> operator()(const at::Tensor& features) const;

 private:
  struct Level : public Module {
    Level(const Scope& scope, int64_t in, int64_t d_model, double scale);
    std::unique_ptr<Sam3Upsample> up0, up1;
    Conv2d conv_1x1, conv_3x3;
  };
  std::vector<std::unique_ptr<Level>> levels_;
};

// PositionEmbeddingSine(num_pos_feats = d, normalize = True) of an h x w
// grid: (1, d, h, w), y channels first.
at::Tensor Sam3SinePositions(int64_t d, int64_t h, int64_t w);

// VETextEncoder: token + position embeddings, causal PE-style blocks,
// ln_final, then every token resized to d_model.
class Sam3TextEncoder : public Module {
 public:
  Sam3TextEncoder(const Scope& scope,
                  const Sam3TextConfig& config,
                  int64_t d_model);
  // (B, L) int64 ids, L <= context_length -> (B, L, width) after ln_final.
  at::Tensor Encode(const at::Tensor& tokens) const;
  // Encode() resized: (B, L, d_model).
  at::Tensor operator()(const at::Tensor& tokens) const;

 private:
  // TextTransformer's own parameters come before its children.
  struct Own : public Module {
    Own(const Scope& scope, const Sam3TextConfig& config);
    at::Tensor positional_embedding, text_projection;
  };
  Sam3TextConfig config_;
  Own own_;
  at::Tensor token_embedding_;
  std::vector<std::unique_ptr<PeBlock>> blocks_;
  LayerNorm ln_final_;
  Linear resizer_;
};

// Outputs of the backbone stage, for the parity tests and the detector.
struct Sam3Backbone {
  at::Tensor vit;                  // (B, width, g, g)
  std::vector<at::Tensor> levels;  // the neck's 4x, 2x, 1x levels
  at::Tensor positions;            // sine encoding of the 1x level
};

class Sam3Model {
 public:
  explicit Sam3Model(const Sam3Config& config);
  Sam3Model(const Sam3Model&) = delete;
  Sam3Model& operator=(const Sam3Model&) = delete;

  const ParamList& params() const { return params_; }
  const Sam3Config& config() const { return config_; }

  Sam3Backbone EncodeImage(const at::Tensor& images) const;
  const Sam3TextEncoder& text() const { return *text_; }

  // The state-dict prefix of every parameter.
  static constexpr const char* kPrefix = "detector.";

 private:
  Sam3Config config_;
  ParamList params_;
  std::unique_ptr<Sam3Vit> vit_;
  std::unique_ptr<Sam3Neck> neck_;
  std::unique_ptr<Sam3TextEncoder> text_;
};

}  // namespace vggt_slam::nn
