// Architecture description of a VGGT network (and of the DINOv2 ViT inside
// it), read from this project's JSON model-config format. The defaults are
// VGGT-1B (facebook/VGGT-1B), so `VggtConfig{}` equals
// models/configs/vggt-1b.json.
//
// JSON layout (every key optional, unknown keys are an error):
//   {"format": "vggt-slam-model/1", "name": "...",
//    "weights": {"file_name", "url", "sha256"},
//    "patch_embed": {ViT keys below}, "aggregator": {...},
//    "camera_head": {...}, "depth_head": {...}, "point_head": {...},
//    "ignored_weight_prefixes": ["track_head."]}
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

// A DINOv2-style vision transformer (also used for SALAD's ViT-B/14).
struct VitConfig {
  int image_size = 518;               // side of the pos-embed grid, in pixels
  int patch_size = 14;                // square patch side, in pixels
  int in_channels = 3;                // image channels
  int embed_dim = 1024;               // token width C
  int depth = 24;                     // number of transformer blocks
  int num_heads = 16;                 // attention heads (C % heads == 0)
  double mlp_ratio = 4.0;             // MLP hidden width = C * ratio
  int num_register_tokens = 4;        // DINOv2 "registers" (0 = none)
  bool layer_scale = true;            // ls1/ls2 gamma on both residuals
  double layer_norm_eps = 1e-6;       // eps of every LayerNorm
  bool interpolate_antialias = true;  // antialiased bicubic pos-embed resize
  // 0: resize the pos-embed grid to an explicit (h, w); > 0: DINOv2's
  // scale-factor form ((h + offset) / M, (w + offset) / M).
  double interpolate_offset = 0.0;

  int grid_size() const { return image_size / patch_size; }
  bool Check(std::string* why) const;
};

// Alternating frame/global attention over the DINO patch tokens.
struct AggregatorConfig {
  int embed_dim = 1024;            // token width C (outputs have 2C)
  int depth = 24;                  // frame/global block pairs
  int num_heads = 16;              // attention heads
  double mlp_ratio = 4.0;          // MLP hidden width = C * ratio
  int num_register_tokens = 4;     // aggregator registers per frame
  bool qk_norm = true;             // LayerNorm on q and k per head
  double rope_frequency = 100.0;   // 2-D RoPE base (0 disables RoPE)
  double layer_norm_eps = 1e-5;    // eps of block and q/k norms
  double layer_scale_init = 0.01;  // only used for random weights

  bool Check(std::string* why) const;
};

struct CameraHeadConfig {
  bool enabled = true;           // build and load camera_head.*
  int trunk_depth = 4;           // transformer blocks in the trunk
  int num_heads = 16;            // trunk attention heads
  double mlp_ratio = 4.0;        // trunk MLP ratio
  int num_iterations = 4;        // refinement iterations
  double layer_norm_eps = 1e-5;  // token/trunk/block norms
  double adaln_eps = 1e-6;       // the affine-free modulation norm

  bool Check(std::string* why) const;
};

enum class DptActivation { kExp, kInvLog, kLinear };
enum class DptConfActivation { kExpPlusOne, kExp, kSigmoid };

struct DptHeadConfig {
  bool enabled = true;  // build and load the head
  int features = 256;   // fusion width
  std::array<int, 4> out_channels = {256, 512, 1024, 1024};  // per stage
  std::array<int, 4> intermediate_layers = {4, 11, 17, 23};  // aggregator
  int output_dim = 2;  // values + 1 confidence
  DptActivation activation = DptActivation::kExp;
  DptConfActivation conf_activation = DptConfActivation::kExpPlusOne;
  bool pos_embed = true;         // add the uv embedding
  double layer_norm_eps = 1e-5;  // the shared token norm

  bool Check(std::string* why) const;
};

struct VggtWeightsInfo {
  std::string file_name = "vggt-1b.safetensors";  // under the weights home
  std::string url =
      "https://huggingface.co/facebook/VGGT-1B/resolve/main/"
      "model.safetensors";
  std::string sha256;  // lowercase hex; empty = not pinned
};

struct VggtConfig {
  std::string name = "vggt-1b";
  VggtWeightsInfo weights;
  VitConfig patch_embed;  // image_size / patch_size of the whole network
  AggregatorConfig aggregator;
  CameraHeadConfig camera_head;
  DptHeadConfig depth_head;
  DptHeadConfig point_head = PointHeadDefaults();
  // Checkpoint entries that are neither expected nor an error (the track
  // head, which this project does not use).
  std::vector<std::string> ignored_weight_prefixes = {"track_head."};

  static DptHeadConfig PointHeadDefaults();
  // Number of special tokens in front of each frame's patches.
  int patch_start_index() const { return 1 + aggregator.num_register_tokens; }
  bool Check(std::string* why) const;
};

// Parses the JSON text; `label` names the source in errors. Throws InputError
// naming the key for malformed JSON, unknown keys, wrong types or a config
// that fails Check().
VggtConfig ParseVggtConfig(const std::string& json_text,
                           const std::string& label);
VggtConfig LoadVggtConfig(const std::filesystem::path& path);

// The config as JSON in the format above (round-trips through the parser).
std::string VggtConfigToJson(const VggtConfig& config);

}  // namespace vggt_slam
