// SAM 3's image detector (facebookresearch/sam3, sam3/model: vitdet.py,
// necks.py, text_encoder_ve.py, position_encoding.py, geometry_encoders.py,
// encoder.py, decoder.py, model_misc.py, maskformer_segmentation.py,
// sam3_image.py) in ATen. Internal to src/nn; the public interface is
// vggt_slam/nn/sam3.h. Parameter names are sam3.pt's ("detector." + the
// Sam3Image state_dict key). Sequences are batch first throughout (the
// reference is mostly sequence first).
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
// channels (the neck's upsamplers; layers.h's keeps the channel count),
// float32 at every precision.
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

// model_misc.py MLP: `layers` Linear layers (layers.N) with ReLU between.
class Sam3Mlp : public Module {
 public:
  Sam3Mlp(
      const Scope& scope, int64_t in, int64_t hidden, int64_t out, int layers);
  at::Tensor operator()(const at::Tensor& x) const;

 private:
  std::vector<std::unique_ptr<Linear>> layers_;
};

// The additive attention bias of a key padding mask (B, N) bool, true =
// padding: (B, 1, 1, N), -inf on padding, 0 elsewhere.
at::Tensor Sam3PaddingBias(const at::Tensor& padding);

// box_ops.py box_cxcywh_to_xyxy.
at::Tensor Sam3BoxesToXyxy(const at::Tensor& cxcywh);

// encoder.py TransformerEncoderLayer, pre-norm: self-attention (positions
// on q and k when `pos_at_self_attn`), cross-attention to a memory
// (positions on its keys when `pos_at_cross_keys`), ReLU feed-forward.
// Used by the fusion encoder and the geometry encoder.
class Sam3EncoderLayer : public Module {
 public:
  Sam3EncoderLayer(const Scope& scope,
                   const Sam3DetectorConfig& config,
                   bool pos_at_self_attn,
                   bool pos_at_cross_keys);
  // Batch first: tgt, query_pos (B, N, d); memory, memory_pos (B, M, d);
  // memory_bias additive over the memory keys, or undefined.
  at::Tensor operator()(const at::Tensor& tgt,
                        const at::Tensor& query_pos,
                        const at::Tensor& memory,
                        const at::Tensor& memory_pos,
                        const at::Tensor& memory_bias) const;

 private:
  bool pos_at_self_attn_, pos_at_cross_keys_;
  PeAttention self_attn_, cross_attn_image_;
  Linear linear1_, linear2_;
  LayerNorm norm1_, norm2_, norm3_;
};

// geometry_encoders.py SequenceGeometryEncoder with an empty prompt (no
// points, boxes or masks): its CLS token, projected and normalised, through
// the layers, which cross-attend the 1x image features.
class Sam3GeometryEncoder : public Module {
 public:
  Sam3GeometryEncoder(const Scope& scope, const Sam3DetectorConfig& config);
  // image, image_pos (B, HW, d) -> (B, 1, d).
  at::Tensor EncodeEmpty(const at::Tensor& image,
                         const at::Tensor& image_pos) const;

 private:
  // Point and box prompts are not ported; their parameters are declared so
  // that the checkpoint validates.
  struct PromptProjections : public Module {
    PromptProjections(const Scope& scope, int64_t d);
    at::Tensor label_embed;
    Linear points_direct_project, points_pool_project, points_pos_enc_project;
    Linear boxes_direct_project;
    Conv2d boxes_pool_project;
    Linear boxes_pos_enc_project;
  };
  at::Tensor cls_embed_;
  PromptProjections prompts_;
  Linear final_proj_;
  LayerNorm norm_, img_pre_norm_;
  std::vector<std::unique_ptr<Sam3EncoderLayer>> layers_;
  LayerNorm encode_norm_;
};

// TransformerEncoderFusion without pooled-text addition: the image tokens
// self-attend (with positions) and cross-attend the prompt.
class Sam3FusionEncoder : public Module {
 public:
  Sam3FusionEncoder(const Scope& scope, const Sam3DetectorConfig& config);
  // image, pos (B, HW, d); prompt (B, L, d) with its padding bias.
  at::Tensor operator()(const at::Tensor& image,
                        const at::Tensor& pos,
                        const at::Tensor& prompt,
                        const at::Tensor& prompt_bias) const;

 private:
  std::vector<std::unique_ptr<Sam3EncoderLayer>> layers_;
};

// decoder.py TransformerDecoderLayer with the presence token in front of
// the queries: self-attention, cross-attention to the prompt, then to the
// image (with the box bias), ReLU feed-forward; post-norm.
class Sam3DecoderLayer : public Module {
 public:
  Sam3DecoderLayer(const Scope& scope, const Sam3DetectorConfig& config);
  // x, pos (B, 1 + Q, d); prompt (B, L, d) and its bias; memory, memory_pos
  // (B, HW, d); box_bias (B, heads, 1 + Q, HW).
  at::Tensor operator()(const at::Tensor& x,
                        const at::Tensor& pos,
                        const at::Tensor& prompt,
                        const at::Tensor& prompt_bias,
                        const at::Tensor& memory,
                        const at::Tensor& memory_pos,
                        const at::Tensor& box_bias) const;

 private:
  PeAttention cross_attn_;
  LayerNorm norm1_;
  PeAttention ca_text_;
  LayerNorm catext_norm_;
  PeAttention self_attn_;
  LayerNorm norm2_;
  Linear linear1_, linear2_;
  LayerNorm norm3_;
};

struct Sam3DecoderOutput {
  at::Tensor hs;               // (layers, B, Q, d), after the output norm
  at::Tensor reference_boxes;  // (layers, B, Q, 4): each layer's input boxes
  at::Tensor presence_logits;  // (layers, B)
};

// decoder.py TransformerDecoder at inference: box refinement, the "log"
// box-relative position bias, the presence token.
class Sam3Decoder : public Module {
 public:
  Sam3Decoder(const Scope& scope, const Sam3DetectorConfig& config);
  // memory, memory_pos (B, h * w, d); prompt (B, L, d) and its bias.
  Sam3DecoderOutput operator()(const at::Tensor& memory,
                               const at::Tensor& memory_pos,
                               int64_t h,
                               int64_t w,
                               const at::Tensor& prompt,
                               const at::Tensor& prompt_bias) const;
  // Boxes (cx, cy, w, h) refined from `reference` (B, Q, 4) by `hs`.
  at::Tensor RefineBoxes(const at::Tensor& reference,
                         const at::Tensor& hs) const;

 private:
  // _get_rpb_matrix: (B, heads, Q, h * w) from the boxes (B, Q, 4).
  at::Tensor BoxBias(const at::Tensor& boxes, int64_t h, int64_t w) const;

  Sam3DetectorConfig config_;
  std::vector<std::unique_ptr<Sam3DecoderLayer>> layers_;
  LayerNorm norm_;
  Sam3Mlp bbox_embed_;
  at::Tensor query_embed_, reference_points_;
  Sam3Mlp box_rpb_x_, box_rpb_y_;
  at::Tensor presence_token_;
  Sam3Mlp presence_head_;
  LayerNorm presence_out_norm_;
  Sam3Mlp ref_point_head_;
};

// DotProductScoring: the queries against the mean of the valid prompt
// tokens after a residual MLP, scaled and clamped to +-12.
class Sam3Scoring : public Module {
 public:
  Sam3Scoring(const Scope& scope, const Sam3DetectorConfig& config);
  // hs (layers, B, Q, d); prompt (B, L, d); padding (B, L) bool ->
  // (layers, B, Q, 1) logits.
  at::Tensor operator()(const at::Tensor& hs,
                        const at::Tensor& prompt,
                        const at::Tensor& padding) const;

 private:
  Sam3Mlp prompt_mlp_;
  LayerNorm prompt_out_norm_;
  Linear prompt_proj_, hs_proj_;
  double scale_;
};

struct Sam3MaskOutput {
  at::Tensor pixel_embed;   // (B, d, 4g, 4g)
  at::Tensor semantic_seg;  // (B, 1, 4g, 4g)
  at::Tensor masks;         // (B, Q, 4g, 4g) logits
};

// UniversalSegmentationHead: the encoder memory cross-attends the prompt,
// replaces the 1x level, a nearest-upsampling pixel decoder brings it to 4x,
// and each query's embedding dots the per-pixel instance embedding.
class Sam3MaskHead : public Module {
 public:
  Sam3MaskHead(const Scope& scope, const Sam3DetectorConfig& config);
  // levels: the neck's 4x, 2x, 1x; memory (B, HW, d); prompt (B, L, d) and
  // its bias; queries (B, Q, d).
  Sam3MaskOutput operator()(const std::vector<at::Tensor>& levels,
                            const at::Tensor& memory,
                            const at::Tensor& prompt,
                            const at::Tensor& prompt_bias,
                            const at::Tensor& queries) const;

 private:
  std::vector<std::unique_ptr<Conv2d>> convs_;
  std::vector<at::Tensor> norm_weights_, norm_biases_;  // GroupNorm(8)
  Sam3Mlp mask_embed_;
  PeAttention cross_attend_prompt_;
  LayerNorm cross_attn_norm_;
  Conv2d semantic_seg_head_, instance_seg_head_;
};

// Everything the detector computes for a batch of images, each with its
// own prompt.
struct Sam3Detection {
  at::Tensor text;      // (B, L, d) text features
  at::Tensor geometry;  // (B, 1, d) empty geometry prompt
  at::Tensor memory;    // (B, HW, d) fusion encoder output
  Sam3DecoderOutput decoder;
  at::Tensor scores;  // (layers, B, Q, 1) logits
  Sam3MaskOutput mask;
  at::Tensor logits;          // (B, Q) the last layer's score logits
  at::Tensor boxes;           // (B, Q, 4) cx, cy, w, h in [0, 1]
  at::Tensor presence_logit;  // (B)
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
  // The detector on encoded images and (B, L) token ids, 0 = padding.
  Sam3Detection Detect(const Sam3Backbone& image,
                       const at::Tensor& tokens) const;

  // The state-dict prefix of every parameter.
  static constexpr const char* kPrefix = "detector.";

 private:
  Sam3Config config_;
  ParamList params_;
  std::unique_ptr<Sam3Vit> vit_;
  std::unique_ptr<Sam3Neck> neck_;
  std::unique_ptr<Sam3TextEncoder> text_;
  std::unique_ptr<Sam3GeometryEncoder> geometry_;
  std::unique_ptr<Sam3FusionEncoder> encoder_;
  std::unique_ptr<Sam3Decoder> decoder_;
  std::unique_ptr<Sam3MaskHead> mask_head_;
  std::unique_ptr<Sam3Scoring> scoring_;
};

}  // namespace vggt_slam::nn
