// Architecture description of a SALAD place-recognition network (Izquierdo &
// Civera, "Optimal Transport Aggregation for Visual Place Recognition",
// CVPR 2024; serizba/salad): a DINOv2 ViT backbone and the SALAD aggregator.
// The defaults are the released model (DINOv2 ViT-B/14 + SALAD with 64
// clusters of 128 dimensions and a 256-d global token, 8448-d descriptor), so
// `SaladConfig{}` equals models/configs/salad-dinov2-b14.json.
//
// JSON layout (every key optional, unknown keys are an error):
//   {"format": "vggt-slam-salad/1", "name": "...",
//    "weights": {"file_name", "url", "sha256"},
//    "backbone": {ViT keys of vggt_config.h VitConfig},
//    "backbone_norm": true,
//    "aggregator": {"num_channels", "num_clusters", "cluster_dim",
//                   "token_dim", "hidden_dim", "sinkhorn_iterations"},
//    "input": {"height", "width"},
//    "ignored_weight_prefixes": []}
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/nn/vggt_config.h"

namespace vggt_slam {

struct SaladAggregatorConfig {
  int num_channels = 768;  // C: width of the backbone tokens
  int num_clusters = 64;   // m: optimal-transport clusters
  int cluster_dim = 128;   // l: features per cluster
  int token_dim = 256;     // g: width of the global (cls) token feature
  // Hidden width of the token, cluster and score MLPs (fixed to 512 in the
  // reference, whatever num_channels is).
  int hidden_dim = 512;
  // Sinkhorn iterations of the log-domain solver: the reference calls it with
  // 3 (its docstrings say 20 or 100).
  int sinkhorn_iterations = 3;

  // m * l + g.
  int descriptor_dim() const { return num_clusters * cluster_dim + token_dim; }
  bool Check(std::string* why) const;
};

struct SaladWeightsInfo {
  std::string file_name = "dino_salad.ckpt";  // under the weights home
  std::string url =
      "https://github.com/serizba/salad/releases/download/v1.0.0/"
      "dino_salad.ckpt";
  std::string sha256;  // lowercase hex; empty = not pinned
};

struct SaladConfig {
  std::string name = "salad-dinov2-b14";
  SaladWeightsInfo weights;
  // DINOv2 ViT-B/14 as torch.hub builds it: 768 wide, 12 blocks of 12
  // heads, no registers, pos-embed resized with plain bicubic by DINOv2's
  // offset scale factors ((h + 0.1) / 37, (w + 0.1) / 37).
  VitConfig backbone = DinoV2VitB14();
  // The wrapper's final LayerNorm on all tokens (norm_layer=True).
  bool backbone_norm = true;
  SaladAggregatorConfig aggregator;
  // Network input size: images are resized (aspect ratio not kept) to
  // input_width x input_height. 224 is the training and the released eval
  // size; multiples of the patch size only.
  int input_height = 224;
  int input_width = 224;
  // Checkpoint entries that are neither expected nor an error.
  std::vector<std::string> ignored_weight_prefixes;

  static VitConfig DinoV2VitB14();
  int descriptor_dim() const { return aggregator.descriptor_dim(); }
  bool Check(std::string* why) const;
};

// Parses the JSON text; `label` names the source in errors. Throws InputError
// naming the key for malformed JSON, unknown keys, wrong types or a config
// that fails Check().
SaladConfig ParseSaladConfig(const std::string& json_text,
                             const std::string& label);
SaladConfig LoadSaladConfig(const std::filesystem::path& path);
// `path` when given, else the built-in SaladConfig{}.
SaladConfig LoadSaladConfigOrDefault(const std::filesystem::path& path);

// The config as JSON in the format above (round-trips through the parser).
std::string SaladConfigToJson(const SaladConfig& config);

}  // namespace vggt_slam
