#include "vit.h"

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

std::vector<std::unique_ptr<Block>> MakeBlocks(const Scope& scope,
                                               const VitConfig& config) {
  BlockOptions options;
  options.attention.dim = config.embed_dim;
  options.attention.num_heads = config.num_heads;
  options.mlp_ratio = config.mlp_ratio;
  options.norm_eps = config.layer_norm_eps;
  options.layer_scale = config.layer_scale;
  std::vector<std::unique_ptr<Block>> blocks;
  for (int i = 0; i < config.depth; ++i) {
    blocks.push_back(std::make_unique<Block>(
        scope / "blocks" / std::to_string(i), options, nullptr));
  }
  return blocks;
}

}  // namespace

VitTokens::VitTokens(const Scope& scope, const VitConfig& config) {
  const int64_t dim = config.embed_dim;
  const int64_t grid = config.grid_size();
  scope.Add("cls_token", {1, 1, dim}, &cls);
  scope.Add("pos_embed", {1, 1 + grid * grid, dim}, &pos_embed);
  if (config.num_register_tokens > 0) {
    scope.Add(
        "register_tokens", {1, config.num_register_tokens, dim}, &registers);
  }
  // Unused at inference, but part of every checkpoint.
  scope.Add("mask_token", {1, dim}, &mask);
}

VisionTransformer::VisionTransformer(const Scope& scope,
                                     const VitConfig& config)
    : config_(config),
      tokens_(scope, config),
      patch_proj_(scope / "patch_embed" / "proj",
                  config.in_channels,
                  config.embed_dim,
                  config.patch_size,
                  config.patch_size),
      blocks_(MakeBlocks(scope, config)),
      norm_(scope / "norm", config.embed_dim, config.layer_norm_eps) {}

at::Tensor VisionTransformer::InterpolatePosEncoding(int64_t height_px,
                                                     int64_t width_px) const {
  const int64_t grid = config_.grid_size();
  const int64_t h = height_px / config_.patch_size;
  const int64_t w = width_px / config_.patch_size;
  const at::Tensor& table = tokens_.pos_embed;
  // DINOv2 skips the resize only for a square input of the training size.
  if (h * w == grid * grid && height_px == width_px) return table;
  const at::Tensor pos_embed = table.to(at::kFloat);
  const int64_t dim = pos_embed.size(-1);
  const at::Tensor class_part = pos_embed.select(1, 0);
  const at::Tensor patch_grid = pos_embed.narrow(1, 1, grid * grid)
                                    .reshape({1, grid, grid, dim})
                                    .permute({0, 3, 1, 2});
  // Exactly F.interpolate's two call forms: an explicit size, or DINOv2's
  // offset scale factors (then the kernel derives the size from them).
  c10::optional<at::IntArrayRef> size;
  c10::optional<at::ArrayRef<double>> scales;
  const std::vector<int64_t> size_hw = {h, w};
  const std::vector<double> scales_hw = {
      (h + config_.interpolate_offset) / grid,
      (w + config_.interpolate_offset) / grid};
  if (config_.interpolate_offset > 0) {
    scales = scales_hw;
  } else {
    size = size_hw;
  }
  const at::Tensor resized =
      config_.interpolate_antialias
          ? at::_upsample_bicubic2d_aa(patch_grid, size, false, scales)
          : at::upsample_bicubic2d(patch_grid, size, false, scales);
  VGGT_SLAM_CHECK(resized.size(2) == h && resized.size(3) == w,
                  "pos-embed resize gave " << resized.sizes());
  return at::cat({class_part.unsqueeze(0),
                  resized.permute({0, 2, 3, 1}).view({1, -1, dim})},
                 1);
}

VitFeatures VisionTransformer::ForwardFeatures(const at::Tensor& images,
                                               bool keep_debug) const {
  const int64_t batch = images.size(0);
  const int64_t height = images.size(2);
  const int64_t width = images.size(3);
  VGGT_SLAM_CHECK(
      height % config_.patch_size == 0 && width % config_.patch_size == 0,
      "image size " << height << "x" << width
                    << " is not a multiple of the patch size");
  at::Tensor x = patch_proj_(images).flatten(2).transpose(1, 2);
  if (x.scalar_type() != at::kFloat) x = x.to(at::kFloat);
  x = at::cat({tokens_.cls.expand({batch, -1, -1}), x}, 1);
  VitFeatures out;
  const at::Tensor pos_embed = InterpolatePosEncoding(height, width);
  x = x + pos_embed;
  const int64_t num_registers = config_.num_register_tokens;
  if (num_registers > 0) {
    x = at::cat({x.narrow(1, 0, 1),
                 tokens_.registers.expand({batch, -1, -1}),
                 x.narrow(1, 1, x.size(1) - 1)},
                1);
  }
  if (keep_debug) {
    out.pos_embed = pos_embed;
    out.tokens_block0_in = x;
  }
  for (const auto& block : blocks_) {
    x = (*block)(x);
    if (keep_debug) out.block_outputs.push_back(x);
  }
  const at::Tensor normed = norm_(x);
  out.cls_token = normed.select(1, 0);
  out.register_tokens = normed.narrow(1, 1, num_registers);
  out.patch_tokens =
      normed.narrow(1, 1 + num_registers, normed.size(1) - 1 - num_registers);
  out.prenorm = x;
  return out;
}

}  // namespace vggt_slam::nn
