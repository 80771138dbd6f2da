// The SALAD place-recognition network (serizba/salad VPRModel) in ATen: the
// DINOv2 backbone wrapper and the SALAD aggregator (optimal-transport
// assignment of local features to clusters with a dustbin). Internal to
// src/nn; the public interface is vggt_slam/nn/salad.h.
#pragma once

#include <memory>

#include "layers.h"
#include "vggt_slam/nn/salad_config.h"
#include "vit.h"
#include "weights.h"

namespace vggt_slam::nn {

struct SaladBackboneOutput {
  at::Tensor features;  // f: (B, C, H/14, W/14) patch tokens, NCHW
  at::Tensor token;     // t: (B, C) cls token
  VitFeatures vit;      // the ViT's outputs (debug fields with keep_debug)
};

// models/backbones/dinov2.py DINOv2: the ViT under "<scope>model.", then
// optionally its final norm on every token, split into the cls token and the
// patch-token map.
class SaladBackbone : public Module {
 public:
  SaladBackbone(const Scope& scope, const VitConfig& vit, bool norm);
  // images: (B, 3, H, W), ImageNet-normalised, H and W multiples of 14.
  SaladBackboneOutput Forward(const at::Tensor& images,
                              bool keep_debug = false) const;

 private:
  VisionTransformer model_;
  bool norm_;
};

struct SaladAggregatorOutput {
  at::Tensor descriptor;  // (B, m*l + g), L2-normalised
  // Only with keep_debug (float32):
  at::Tensor cluster_features;  // (B, l, n)
  at::Tensor scores;            // (B, m, n)
  at::Tensor token;             // (B, g) before normalisation
  at::Tensor log_p;             // (B, m+1, n), dustbin row last
  at::Tensor p;                 // (B, m, n) = exp(log_p) without the dustbin
  at::Tensor vlad_raw;          // (B, l, m) before normalisation
};

// models/aggregators/salad.py SALAD (eval mode: dropout is the identity).
class SaladAggregator : public Module {
 public:
  SaladAggregator(const Scope& scope, const SaladAggregatorConfig& config);
  // features: (B, C, h, w); token: (B, C).
  SaladAggregatorOutput Forward(const at::Tensor& features,
                                const at::Tensor& token,
                                bool keep_debug = false) const;

 private:
  // Linear (or 1x1 conv) -> ReLU -> Linear (or 1x1 conv) on the last
  // dimension; Dropout sits between them in the reference and is a no-op.
  struct TwoLayerMlp {
    const at::Tensor *w0, *b0, *w1, *b1;
    at::Tensor operator()(const at::Tensor& x) const;
  };

  // The learned dustbin score z, a 0-dim parameter. It is the module's own
  // parameter, so it comes before the children in state_dict order.
  struct DustBin : public Module {
    explicit DustBin(const Scope& scope);
    at::Tensor value;
  };

  SaladAggregatorConfig config_;
  DustBin dust_bin_;
  Linear token_0_, token_2_;
  Conv2d cluster_0_, cluster_3_;
  Conv2d score_0_, score_3_;
};

// log(P) of the optimal transport of n features to m clusters plus a dustbin
// (SuperGlue's log-domain Sinkhorn as SALAD calls it, reg = 1): `scores`
// (B, m, n) float32 gains a last row filled with `dust_bin`; marginals are
// 1/(n+m) for every cluster and feature and (n-m)/(n+m) for the dustbin;
// `iterations` alternating row/column updates starting from zero
// potentials; the result is scaled by n+m so that columns sum to 1.
at::Tensor SaladLogOptimalTransport(const at::Tensor& scores,
                                    const at::Tensor& dust_bin,
                                    int iterations);

// Where SALAD's parameters live: Linear/1x1-conv weights in `compute`,
// everything else, and the patch embedding (one small convolution, kept
// independent of the CPU's low-precision convolution kernels), float32.
PlacementFn SaladPlacement(at::ScalarType compute, at::Device device);

// VPRModel: "backbone." + "aggregator.".
class SaladModel {
 public:
  explicit SaladModel(const SaladConfig& config);
  SaladModel(const SaladModel&) = delete;
  SaladModel& operator=(const SaladModel&) = delete;

  const ParamList& params() const { return params_; }
  const SaladConfig& config() const { return config_; }
  const SaladBackbone& backbone() const { return *backbone_; }
  const SaladAggregator& aggregator() const { return *aggregator_; }

  // images: (B, 3, H, W) ImageNet-normalised -> (B, descriptor_dim) float32.
  at::Tensor Forward(const at::Tensor& images) const;

 private:
  SaladConfig config_;
  ParamList params_;
  std::unique_ptr<SaladBackbone> backbone_;
  std::unique_ptr<SaladAggregator> aggregator_;
};

}  // namespace vggt_slam::nn
