#include "vggt_slam/nn/salad_config.h"

#include "config_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

using nn::Fail;
using nn::Json;
using nn::ObjectReader;

constexpr const char* kFormat = "vggt-slam-salad/1";

}  // namespace

VitConfig SaladConfig::DinoV2VitB14() {
  VitConfig vit;
  vit.embed_dim = 768;
  vit.depth = 12;
  vit.num_heads = 12;
  vit.num_register_tokens = 0;
  vit.interpolate_antialias = false;
  vit.interpolate_offset = 0.1;
  return vit;
}

bool SaladAggregatorConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(num_channels > 0, num_channels, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_clusters > 0, num_clusters, "> 0");
  VGGT_SLAM_CHECK_OPTION(cluster_dim > 0, cluster_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(token_dim > 0, token_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(hidden_dim > 0, hidden_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(sinkhorn_iterations > 0, sinkhorn_iterations, "> 0");
  return true;
}

bool SaladConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_NESTED_OPTIONS(backbone);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(aggregator);
  if (backbone.embed_dim != aggregator.num_channels) {
    return Fail(why, "aggregator.num_channels must equal backbone.embed_dim");
  }
  const int patch = backbone.patch_size;
  if (input_height <= 0 || input_width <= 0 || input_height % patch != 0 ||
      input_width % patch != 0) {
    return Fail(why,
                "input height and width must be positive multiples of the "
                "patch size (" +
                    std::to_string(patch) + ")");
  }
  // The dustbin's marginal is log(n - m): more patches than clusters.
  const int num_patches = (input_height / patch) * (input_width / patch);
  if (num_patches <= aggregator.num_clusters) {
    return Fail(why,
                "the input must have more patches (" +
                    std::to_string(num_patches) + ") than clusters (" +
                    std::to_string(aggregator.num_clusters) + ")");
  }
  return true;
}

SaladConfig ParseSaladConfig(const std::string& json_text,
                             const std::string& label) {
  const Json json = nn::ParseConfigJson(json_text, label);
  SaladConfig config;
  ObjectReader r(json, "", label);
  nn::CheckConfigFormat(&r, kFormat, label);
  r.Read("name", &config.name);
  nn::ReadWeightsInfo(&r, "weights", label, &config.weights);
  if (const Json* j = r.Child("backbone")) {
    nn::ReadVitConfig(*j, "backbone", label, &config.backbone);
  }
  r.Read("backbone_norm", &config.backbone_norm);
  if (const Json* j = r.Child("aggregator")) {
    ObjectReader a(*j, "aggregator", label);
    SaladAggregatorConfig& c = config.aggregator;
    a.Read("num_channels", &c.num_channels);
    a.Read("num_clusters", &c.num_clusters);
    a.Read("cluster_dim", &c.cluster_dim);
    a.Read("token_dim", &c.token_dim);
    a.Read("hidden_dim", &c.hidden_dim);
    a.Read("sinkhorn_iterations", &c.sinkhorn_iterations);
    a.RejectUnknown();
  }
  if (const Json* j = r.Child("input")) {
    ObjectReader in(*j, "input", label);
    in.Read("height", &config.input_height);
    in.Read("width", &config.input_width);
    in.RejectUnknown();
  }
  r.ReadStrings("ignored_weight_prefixes", &config.ignored_weight_prefixes);
  r.RejectUnknown();
  std::string why;
  if (!config.Check(&why)) {
    VGGT_SLAM_THROW_INPUT(label << ": invalid SALAD model config: " << why);
  }
  return config;
}

SaladConfig LoadSaladConfig(const std::filesystem::path& path) {
  return ParseSaladConfig(nn::ReadConfigFile(path), path.string());
}

SaladConfig LoadSaladConfigOrDefault(const std::filesystem::path& path) {
  return path.empty() ? SaladConfig{} : LoadSaladConfig(path);
}

std::string SaladConfigToJson(const SaladConfig& c) {
  const SaladAggregatorConfig& a = c.aggregator;
  const Json json{
      {"format", kFormat},
      {"name", c.name},
      {"weights", nn::WeightsInfoToJson(c.weights)},
      {"backbone", nn::VitConfigToJson(c.backbone)},
      {"backbone_norm", c.backbone_norm},
      {"aggregator",
       {{"num_channels", a.num_channels},
        {"num_clusters", a.num_clusters},
        {"cluster_dim", a.cluster_dim},
        {"token_dim", a.token_dim},
        {"hidden_dim", a.hidden_dim},
        {"sinkhorn_iterations", a.sinkhorn_iterations}}},
      {"input", {{"height", c.input_height}, {"width", c.input_width}}},
      {"ignored_weight_prefixes", c.ignored_weight_prefixes}};
  return json.dump(2) + "\n";
}

}  // namespace vggt_slam
