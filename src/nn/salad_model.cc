#include "salad_model.h"

#include <cmath>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::nn {
namespace {

// F.normalize(x, p=2, dim): x / max(||x||, 1e-12).
at::Tensor L2Normalize(const at::Tensor& x, int64_t dim) {
  return x / x.norm(2, dim, /*keepdim=*/true).clamp_min(1e-12);
}

at::Tensor ToFloat(const at::Tensor& x) {
  return x.scalar_type() == at::kFloat ? x : x.to(at::kFloat);
}

}  // namespace

SaladBackbone::SaladBackbone(const Scope& scope,
                             const VitConfig& vit,
                             bool norm)
    : model_(scope / "model", vit), norm_(norm) {}

SaladBackboneOutput SaladBackbone::Forward(const at::Tensor& images,
                                           bool keep_debug) const {
  SaladBackboneOutput out;
  out.vit = model_.ForwardFeatures(images, keep_debug);
  const int64_t batch = images.size(0);
  const int64_t patch = model_.config().patch_size;
  const int64_t h = images.size(2) / patch;
  const int64_t w = images.size(3) / patch;
  at::Tensor patches;
  if (norm_) {
    out.token = out.vit.cls_token;
    patches = out.vit.patch_tokens;
  } else {
    out.token = out.vit.prenorm.select(1, 0);
    patches = out.vit.prenorm.narrow(1, 1, h * w);
  }
  out.features =
      patches.reshape({batch, h, w, patches.size(-1)}).permute({0, 3, 1, 2});
  return out;
}

SaladAggregator::DustBin::DustBin(const Scope& scope) {
  scope.Add("dust_bin", {}, &value);
}

SaladAggregator::SaladAggregator(const Scope& scope,
                                 const SaladAggregatorConfig& config)
    : config_(config),
      dust_bin_(scope),
      token_0_(scope / "token_features" / "0",
               config.num_channels,
               config.hidden_dim),
      token_2_(
          scope / "token_features" / "2", config.hidden_dim, config.token_dim),
      cluster_0_(scope / "cluster_features" / "0",
                 config.num_channels,
                 config.hidden_dim,
                 1),
      cluster_3_(scope / "cluster_features" / "3",
                 config.hidden_dim,
                 config.cluster_dim,
                 1),
      score_0_(
          scope / "score" / "0", config.num_channels, config.hidden_dim, 1),
      score_3_(
          scope / "score" / "3", config.hidden_dim, config.num_clusters, 1) {}

at::Tensor SaladAggregator::TwoLayerMlp::operator()(const at::Tensor& x) const {
  // A 1x1 conv is a Linear on the channel axis; its weight (out, in, 1, 1)
  // is viewed as (out, in).
  const at::Tensor hidden =
      at::relu(at::linear(x.to(w0->scalar_type()), w0->flatten(1), *b0));
  return at::linear(hidden, w1->flatten(1), *b1);
}

at::Tensor SaladLogOptimalTransport(const at::Tensor& scores,
                                    const at::Tensor& dust_bin,
                                    int iterations) {
  const int64_t batch = scores.size(0);
  const int64_t m = scores.size(1);
  const int64_t n = scores.size(2);
  VGGT_SLAM_CHECK(n > m,
                  "optimal transport needs more features (" << n
                                                            << ") than "
                                                               "clusters ("
                                                            << m << ")");
  const at::TensorOptions options = scores.options();
  const at::Tensor couplings = at::cat(
      {scores, dust_bin.to(options).reshape({1, 1, 1}).expand({batch, 1, n})},
      1);
  // The reference computes the marginals in the scores' dtype (float32).
  const at::Tensor norm =
      -at::log(at::scalar_tensor(static_cast<double>(m + n), options));
  const at::Tensor dustbin_mass =
      at::log(at::scalar_tensor(static_cast<double>(n - m), options)) + norm;
  const at::Tensor log_mu =
      at::cat({norm.expand({m}), dustbin_mass.reshape({1})}).unsqueeze(0);
  const at::Tensor log_nu = norm.expand({1, n});
  at::Tensor u = at::zeros({batch, m + 1}, options);
  at::Tensor v = at::zeros({batch, n}, options);
  for (int i = 0; i < iterations; ++i) {
    u = log_mu - at::logsumexp(couplings + v.unsqueeze(1), {2});
    v = log_nu - at::logsumexp(couplings + u.unsqueeze(2), {1});
  }
  return couplings + u.unsqueeze(2) + v.unsqueeze(1) - norm;
}

SaladAggregatorOutput SaladAggregator::Forward(const at::Tensor& features,
                                               const at::Tensor& token,
                                               bool keep_debug) const {
  // (B, C, h, w) -> (B, n, C): the n locations in row-major order.
  const at::Tensor locations = features.flatten(2).transpose(1, 2);
  const TwoLayerMlp cluster_mlp{&cluster_0_.weight,
                                &cluster_0_.bias,
                                &cluster_3_.weight,
                                &cluster_3_.bias};
  const TwoLayerMlp score_mlp{
      &score_0_.weight, &score_0_.bias, &score_3_.weight, &score_3_.bias};
  const TwoLayerMlp token_mlp{
      &token_0_.weight, &token_0_.bias, &token_2_.weight, &token_2_.bias};
  // The transport and the aggregation run in float32 whatever the MLPs ran
  // in (as under autocast, where logsumexp and exp are float32 ops).
  const at::Tensor cluster_features =
      ToFloat(cluster_mlp(locations)).transpose(1, 2);  // (B, l, n)
  const at::Tensor scores = ToFloat(score_mlp(locations)).transpose(1, 2);
  const at::Tensor global = ToFloat(token_mlp(token));  // (B, g)
  const at::Tensor log_p = SaladLogOptimalTransport(
      scores, dust_bin_.value, config_.sinkhorn_iterations);
  const at::Tensor p = at::exp(log_p).narrow(1, 0, config_.num_clusters);
  // V[b, i, j] = sum_n F[b, i, n] P[b, j, n].
  const at::Tensor vlad = at::bmm(cluster_features, p.transpose(1, 2));
  SaladAggregatorOutput out;
  // Each cluster's column normalised over the cluster_dim axis, flattened
  // l-major (element (i, j) at i * m + j), after the normalised token.
  out.descriptor = L2Normalize(
      at::cat({L2Normalize(global, -1), L2Normalize(vlad, 1).flatten(1)}, -1),
      -1);
  if (keep_debug) {
    out.cluster_features = cluster_features;
    out.scores = scores;
    out.token = global;
    out.log_p = log_p;
    out.p = p;
    out.vlad_raw = vlad;
  }
  return out;
}

PlacementFn SaladPlacement(at::ScalarType compute, at::Device device) {
  return [compute, device](const ParamSlot& slot) {
    const bool low = slot.low_precision_ok &&
                     !StartsWith(slot.name, "backbone.model.patch_embed.");
    return Placement{low ? compute : at::kFloat, device};
  };
}

SaladModel::SaladModel(const SaladConfig& config) : config_(config) {
  std::string why;
  VGGT_SLAM_CHECK(config.Check(&why), "invalid SALAD config: " << why);
  const Scope root(&params_, "");
  backbone_ = std::make_unique<SaladBackbone>(
      root / "backbone", config.backbone, config.backbone_norm);
  aggregator_ =
      std::make_unique<SaladAggregator>(root / "aggregator", config.aggregator);
}

at::Tensor SaladModel::Forward(const at::Tensor& images) const {
  const SaladBackboneOutput features = backbone_->Forward(images);
  return aggregator_->Forward(features.features, features.token).descriptor;
}

}  // namespace vggt_slam::nn
