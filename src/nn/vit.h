// The DINOv2 vision transformer (facebookresearch/dinov2, as vendored by
// VGGT): patch embedding, [cls, registers, patches] tokens with an
// interpolated positional embedding, pre-norm blocks with LayerScale, final
// LayerNorm. One configurable implementation serves VGGT's ViT-L/14 with 4
// registers and SALAD's ViT-B/14 without registers.
#pragma once

#include <memory>
#include <vector>

#include "layers.h"
#include "vggt_slam/nn/vggt_config.h"

namespace vggt_slam::nn {

// DINOv2's forward_features() outputs.
struct VitFeatures {
  at::Tensor cls_token;        // (B, C) after the final norm
  at::Tensor register_tokens;  // (B, registers, C) after the final norm
  at::Tensor patch_tokens;     // (B, h*w, C) after the final norm
  at::Tensor prenorm;          // (B, 1+registers+h*w, C) before it
  // Only with keep_debug: the interpolated embedding (1, 1+h*w, C), the
  // tokens entering block 0 and the output of every block.
  at::Tensor pos_embed;
  at::Tensor tokens_block0_in;
  std::vector<at::Tensor> block_outputs;
};

// The learned tokens of the ViT, declared first as in the reference.
struct VitTokens : public Module {
  VitTokens(const Scope& scope, const VitConfig& config);

  at::Tensor cls, pos_embed, registers, mask;
};

class VisionTransformer : public Module {
 public:
  VisionTransformer(const Scope& scope, const VitConfig& config);

  // images: (B, in_channels, H, W), already normalised, H and W multiples of
  // the patch size.
  VitFeatures ForwardFeatures(const at::Tensor& images,
                              bool keep_debug = false) const;

  // The positional embedding for an (height_px x width_px) input, float32,
  // (1, 1 + h*w, C): the patch part bicubically resized from the training
  // grid exactly as DINOv2's interpolate_pos_encoding.
  at::Tensor InterpolatePosEncoding(int64_t height_px, int64_t width_px) const;

  const VitConfig& config() const { return config_; }

 private:
  VitConfig config_;
  VitTokens tokens_;
  Conv2d patch_proj_;
  std::vector<std::unique_ptr<Block>> blocks_;
  LayerNorm norm_;
};

}  // namespace vggt_slam::nn
