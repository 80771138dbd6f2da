// The VGGT network (facebookresearch/vggt) in ATen: the aggregator
// (DINOv2 patch embed + alternating frame/global attention), the camera head
// and the DPT depth/point heads, plus the pose-encoding conversions. Internal
// to src/nn; the public interface is vggt_slam/nn/vggt.h.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "layers.h"
#include "vggt_slam/nn/vggt_config.h"
#include "vit.h"

namespace vggt_slam::nn {

struct AggregatorRun {
  bool keep_all_layers = false;  // keep every output (else keep_layers)
  std::set<int> keep_layers;     // outputs to keep (indices < depth)
  // Global blocks whose q/k/v to capture.
  std::set<int> capture_global_blocks;
  // Stop after this frame/global block pair (< 0: run all).
  int stop_after_block = -1;
  bool keep_debug = false;
};

struct AggregatorOutput {
  // depth entries of (B, S, P, 2C) = cat(frame block i, global block i);
  // entries not kept are undefined.
  std::vector<at::Tensor> layers;
  int patch_start_index = 0;
  std::map<int, AttentionCapture> global_captures;
  at::Tensor global_positions;  // (B, S*P, 2) int64 RoPE positions
  // keep_debug only:
  at::Tensor images_normalized;  // (B*S, 3, H, W)
  at::Tensor patch_tokens;       // (B*S, h*w, C) from DINO
  at::Tensor tokens_block0_in;   // (B*S, P, C)
  at::Tensor positions;          // (B*S, P, 2) int64
};

class Aggregator : public Module {
 public:
  Aggregator(const Scope& scope, const VggtConfig& config);
  // images: (B, S, 3, H, W) in [0, 1].
  AggregatorOutput Forward(const at::Tensor& images,
                           const AggregatorRun& run) const;

 private:
  struct Tokens : public Module {
    Tokens(const Scope& scope, const VggtConfig& config);
    at::Tensor camera, registers;
  };
  // (1, 2, n, C) -> (B*S, n, C): set 0 for frame 0, set 1 for the others.
  static at::Tensor ExpandPerFrame(const at::Tensor& token_sets,
                                   int64_t batch,
                                   int64_t frames);

  AggregatorConfig config_;
  int patch_size_;
  std::unique_ptr<Rope2d> rope_;
  Tokens tokens_;
  VisionTransformer patch_embed_;
  std::vector<std::unique_ptr<Block>> frame_blocks_, global_blocks_;
};

struct CameraHeadDebug {
  at::Tensor token_norm_out;          // (B, S, 2C)
  std::vector<at::Tensor> trunk_out;  // per iteration
};

class CameraHead : public Module {
 public:
  CameraHead(const Scope& scope, const CameraHeadConfig& config, int dim_in);
  // last_layer: (B, S, P, 2C), the aggregator's last output. Returns the
  // activated pose encoding (B, S, 9) after every iteration.
  std::vector<at::Tensor> Forward(const at::Tensor& last_layer,
                                  CameraHeadDebug* debug = nullptr) const;

 private:
  struct Tokens : public Module {
    explicit Tokens(const Scope& scope);
    at::Tensor empty_pose;
  };
  CameraHeadConfig config_;
  Tokens tokens_;
  std::vector<std::unique_ptr<Block>> trunk_;
  LayerNorm token_norm_, trunk_norm_;
  Linear embed_pose_, modulation_;
  Mlp pose_branch_;
  LayerNorm adaln_norm_;
};

struct DptDebug {
  std::vector<at::Tensor> stage_resized;    // 4 entries
  std::map<int, at::Tensor> refinenet_out;  // keys 1..4
  at::Tensor output_conv1_out, output_conv2_out;
};

struct DptOutput {
  at::Tensor values;      // (B, S, H, W, output_dim - 1)
  at::Tensor confidence;  // (B, S, H, W)
};

class DptHead : public Module {
 public:
  DptHead(const Scope& scope,
          const DptHeadConfig& config,
          int dim_in,
          int patch_size);
  // layers: the aggregator outputs (only intermediate_layers are read);
  // image size (height, width) in pixels; frames_per_chunk bounds the peak
  // memory (<= 0: all frames at once). Debug tensors (first chunk only).
  DptOutput Forward(const std::vector<at::Tensor>& layers,
                    int64_t height,
                    int64_t width,
                    int patch_start_index,
                    int frames_per_chunk,
                    DptDebug* debug = nullptr) const;
  const DptHeadConfig& config() const { return config_; }

  class ResidualConvUnit : public Module {
   public:
    ResidualConvUnit(const Scope& scope, int64_t features);
    at::Tensor operator()(const at::Tensor& x) const;

   private:
    Conv2d conv1_, conv2_;
  };
  class FusionBlock : public Module {
   public:
    FusionBlock(const Scope& scope, int64_t features, bool has_residual);
    // size: output (h, w); empty = twice the input.
    at::Tensor operator()(const at::Tensor& x,
                          const at::Tensor& skip,
                          std::vector<int64_t> size) const;

   private:
    Conv2d out_conv_;
    std::unique_ptr<ResidualConvUnit> unit1_;
    ResidualConvUnit unit2_;
  };

 private:
  DptOutput ForwardChunk(const std::vector<at::Tensor>& layers,
                         int64_t frame_begin,
                         int64_t frame_end,
                         int64_t height,
                         int64_t width,
                         int patch_start_index,
                         DptDebug* debug) const;

  DptHeadConfig config_;
  int patch_size_;
  LayerNorm norm_;
  std::vector<std::unique_ptr<Conv2d>> projects_;
  std::unique_ptr<ConvTranspose2d> resize0_, resize1_;
  std::unique_ptr<Conv2d> resize3_;
  std::vector<std::unique_ptr<Conv2d>> layer_rn_;
  std::vector<std::unique_ptr<FusionBlock>> refinenets_;  // refinenet1..4
  std::unique_ptr<Conv2d> output_conv1_, output_conv2a_, output_conv2b_;
};

// The uv positional embedding of the DPT heads, added to x (N, C, h, w) for
// an image of width/height `aspect_ratio` (float32, as in the reference).
at::Tensor AddUvPositionEmbedding(const at::Tensor& x, double aspect_ratio);

struct VggtRun {
  bool camera = true;        // run the camera head
  bool depth = true;         // run the depth head
  bool points = false;       // run the point head
  int frames_per_chunk = 8;  // DPT frame chunk (<= 0: all at once)
  std::set<int> capture_global_blocks;
  bool keep_all_layers = false;  // keep all 24 aggregator outputs
};

struct VggtPredictions {
  at::Tensor pose_enc;                         // (B, S, 9)
  std::vector<at::Tensor> pose_enc_list;       // per camera iteration
  at::Tensor depth, depth_conf;                // (B,S,H,W,1), (B,S,H,W)
  at::Tensor world_points, world_points_conf;  // (B,S,H,W,3), (B,S,H,W)
  AggregatorOutput aggregator;
};

class VggtModel : public Module {
 public:
  explicit VggtModel(const VggtConfig& config);

  // images: (B, S, 3, H, W) in [0, 1], H and W multiples of the patch size.
  VggtPredictions Forward(const at::Tensor& images, const VggtRun& run) const;

  const VggtConfig& config() const { return config_; }
  // Every parameter of the tree in state_dict order (names, shapes, slots).
  const ParamList& params() const { return params_; }
  const Aggregator& aggregator() const { return *aggregator_; }
  const CameraHead* camera_head() const { return camera_head_.get(); }
  const DptHead* depth_head() const { return depth_head_.get(); }
  const DptHead* point_head() const { return point_head_.get(); }

 private:
  VggtConfig config_;
  ParamList params_;
  std::unique_ptr<Aggregator> aggregator_;
  std::unique_ptr<CameraHead> camera_head_;
  std::unique_ptr<DptHead> point_head_;
  std::unique_ptr<DptHead> depth_head_;
};

// The reference pose_encoding_to_extri_intri for "absT_quaR_FoV":
// pose_enc (..., 9) = [t, quaternion xyzw, fov_h, fov_w] -> extrinsic
// (..., 3, 4) camera-from-world [R | t] and intrinsic (..., 3, 3) in pixels of
// the (height, width) network input.
std::pair<at::Tensor, at::Tensor> PoseEncodingToExtrinsicIntrinsic(
    const at::Tensor& pose_enc, int64_t height, int64_t width);

}  // namespace vggt_slam::nn
