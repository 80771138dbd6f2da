// Architecture description of a Perception Encoder CLIP model (PE-Core;
// Bolya et al., "Perception Encoder", 2025; facebookresearch/perception_models,
// core/vision_encoder): a ViT image tower with 2-D RoPE and attention pooling
// and a CLIP text tower, both projected into one embedding space. The
// defaults are PE-Core-L14-336 (the model the released VGGT-SLAM uses), so
// `PeCoreConfig{}` equals models/configs/pe-core-l14-336.json.
//
// JSON layout (every key optional, unknown keys are an error):
//   {"format": "vggt-slam-pe-core/1", "name": "...",
//    "weights": {"file_name", "url", "sha256"},
//    "vision": {"image_size", "patch_size", "width", "layers", "heads",
//               "mlp_ratio", "output_dim", "use_cls_token",
//               "attn_pooler_heads", "layer_norm_eps", "rope_theta"},
//    "text": {"context_length", "vocab_size", "width", "layers", "heads",
//             "mlp_ratio", "output_dim", "layer_norm_eps"},
//    "ignored_weight_prefixes": []}
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/nn/clip_text_config.h"

namespace vggt_slam {

// The image tower (the reference's VisionTransformer with pool_type "attn",
// absolute positions, 2-D RoPE, ln_pre/ln_post and no LayerScale, as every
// PE-Core CLIP model is configured).
struct PeVisionConfig {
  int image_size = 336;          // training input side in pixels (squashed)
  int patch_size = 14;           // square patch side in pixels
  int width = 1024;              // token width
  int layers = 24;               // transformer blocks
  int heads = 16;                // attention heads (width % heads == 0)
  double mlp_ratio = 4.0;        // MLP hidden width = int(width * ratio)
  int output_dim = 1024;         // projected embedding width
  bool use_cls_token = true;     // a class token before the patches
  int attn_pooler_heads = 8;     // heads of the attention-pooling probe
  double layer_norm_eps = 1e-5;  // eps of every LayerNorm
  double rope_theta = 10000.0;   // RoPE frequency base

  int grid_size() const { return image_size / patch_size; }
  bool Check(std::string* why) const;
};

// The text tower (the reference's TextTransformer: causal mask, pooled at the
// end-of-text token, projection without bias).
struct PeTextConfig : ClipTextConfig {
  int output_dim = 1024;  // projected embedding width

  bool Check(std::string* why) const;
};

struct PeCoreWeightsInfo {
  std::string file_name = "PE-Core-L14-336.pt";  // under the weights home
  std::string url =
      "https://huggingface.co/facebook/PE-Core-L14-336/resolve/main/"
      "PE-Core-L14-336.pt";
  std::string sha256;  // lowercase hex; empty = not pinned
};

struct PeCoreConfig {
  std::string name = "pe-core-l14-336";
  PeCoreWeightsInfo weights;
  PeVisionConfig vision;
  PeTextConfig text;
  // Checkpoint entries that are neither expected nor an error.
  std::vector<std::string> ignored_weight_prefixes;

  // The shared embedding width (vision.output_dim == text.output_dim).
  int embedding_dim() const { return vision.output_dim; }
  bool Check(std::string* why) const;
};

// Parses the JSON text; `label` names the source in errors. Throws InputError
// naming the key for malformed JSON, unknown keys, wrong types or a config
// that fails Check().
PeCoreConfig ParsePeCoreConfig(const std::string& json_text,
                               const std::string& label);
PeCoreConfig LoadPeCoreConfig(const std::filesystem::path& path);
// `path` when given, else the built-in PeCoreConfig{}.
PeCoreConfig LoadPeCoreConfigOrDefault(const std::filesystem::path& path);

// The config as JSON in the format above (round-trips through the parser).
std::string PeCoreConfigToJson(const PeCoreConfig& config);

}  // namespace vggt_slam
