// Architecture description of SAM 3's image detector (Carion et al., "SAM 3:
// Segment Anything with Concepts", 2025; facebookresearch/sam3,
// sam3/model_builder.py build_sam3_image_model): a windowed/global ViT with
// 2-D RoPE and a simple feature pyramid, a CLIP-style text encoder, a
// geometry-prompt encoder, a fusion encoder, a DETR decoder with box
// refinement and a presence token, dot-product scoring and a mask head.
// The defaults are the released model, so `Sam3Config{}` equals
// models/configs/sam3.json.
//
// JSON layout (every key optional, unknown keys are an error):
//   {"format": "vggt-slam-sam3/1", "name": "...",
//    "weights": {"file_name", "url", "sha256"},
//    "vision": {"image_size", "patch_size", "width", "layers", "heads",
//               "mlp_ratio", "pretrain_image_size", "window_size",
//               "global_blocks", "layer_norm_eps", "rope_theta"},
//    "text": {"context_length", "vocab_size", "width", "layers", "heads",
//             "mlp_ratio", "layer_norm_eps"},
//    "detector": {"d_model", "heads", "ffn_dim", "encoder_layers",
//                 "decoder_layers", "geometry_layers", "num_queries",
//                 "scoring_hidden_dim"},
//    "ignored_weight_prefixes": []}
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/nn/clip_text_config.h"

namespace vggt_slam {

// The ViTDet trunk (vitdet.py ViT as the builder configures it: absolute
// positions tiled from the pretraining grid, a class-token position that is
// dropped, no patch-embedding bias, ln_pre, RoPE interpolated to the window
// grid, no relative positions, no LayerScale).
struct Sam3VisionConfig {
  int image_size = 1008;          // square model input in pixels
  int patch_size = 14;            // square patch side in pixels
  int width = 1024;               // token width
  int layers = 32;                // transformer blocks
  int heads = 16;                 // attention heads
  double mlp_ratio = 4.625;       // MLP hidden width = int(width * ratio)
  int pretrain_image_size = 336;  // side of the position-embedding grid
  int window_size = 24;           // window side in patches
  std::vector<int> global_blocks = {7, 15, 23, 31};  // the others windowed
  double layer_norm_eps = 1e-5;                      // eps of every LayerNorm
  double rope_theta = 10000.0;                       // RoPE frequency base

  int grid_size() const { return image_size / patch_size; }
  int pretrain_grid_size() const { return pretrain_image_size / patch_size; }
  bool IsGlobal(int block) const;
  bool Check(std::string* why) const;
};

// VETextEncoder: a causal CLIP text transformer whose every token (not a
// pooled one) is resized to the detector width.
using Sam3TextConfig = ClipTextConfig;

// Everything after the backbones, at one width.
struct Sam3DetectorConfig {
  int d_model = 256;              // neck, prompt, encoder and decoder width
  int heads = 8;                  // heads of every attention after the ViT
  int ffn_dim = 2048;             // encoder/decoder feed-forward width
  int encoder_layers = 6;         // fusion encoder layers
  int decoder_layers = 6;         // DETR decoder layers
  int geometry_layers = 3;        // geometry-prompt encoder layers
  int num_queries = 200;          // object queries
  int scoring_hidden_dim = 2048;  // dot-product scoring's prompt MLP

  bool Check(std::string* why) const;
};

struct Sam3WeightsInfo {
  std::string file_name = "sam3.pt";  // under the weights home
  // Gated: the download needs a Hugging Face token (models/download_sam3.sh).
  std::string url = "https://huggingface.co/facebook/sam3/resolve/main/sam3.pt";
  std::string sha256;  // lowercase hex; empty = not pinned
};

struct Sam3Config {
  std::string name = "sam3";
  Sam3WeightsInfo weights;
  Sam3VisionConfig vision;
  Sam3TextConfig text;
  Sam3DetectorConfig detector;
  // Checkpoint entries that are neither expected nor an error.
  std::vector<std::string> ignored_weight_prefixes;

  bool Check(std::string* why) const;
};

// Parses the JSON text; `label` names the source in errors. Throws InputError
// naming the key for malformed JSON, unknown keys, wrong types or a config
// that fails Check().
Sam3Config ParseSam3Config(const std::string& json_text,
                           const std::string& label);
Sam3Config LoadSam3Config(const std::filesystem::path& path);
// `path` when given, else the built-in Sam3Config{}.
Sam3Config LoadSam3ConfigOrDefault(const std::filesystem::path& path);

// The config as JSON in the format above (round-trips through the parser).
std::string Sam3ConfigToJson(const Sam3Config& config);

}  // namespace vggt_slam
