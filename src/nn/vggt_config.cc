#include "vggt_slam/nn/vggt_config.h"

#include "config_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

using nn::Fail;
using nn::Json;
using nn::ObjectReader;

constexpr const char* kFormat = "vggt-slam-model/1";

struct EnumName {
  int value;
  const char* name;
};
constexpr EnumName kActivations[] = {
    {static_cast<int>(DptActivation::kExp), "exp"},
    {static_cast<int>(DptActivation::kInvLog), "inv_log"},
    {static_cast<int>(DptActivation::kLinear), "linear"}};
constexpr EnumName kConfActivations[] = {
    {static_cast<int>(DptConfActivation::kExpPlusOne), "expp1"},
    {static_cast<int>(DptConfActivation::kExp), "expp0"},
    {static_cast<int>(DptConfActivation::kSigmoid), "sigmoid"}};

template <size_t N>
const char* NameOf(const EnumName (&table)[N], int value) {
  for (const EnumName& entry : table) {
    if (entry.value == value) return entry.name;
  }
  return "?";
}

template <size_t N>
int ValueOf(const EnumName (&table)[N],
            const std::string& name,
            const std::string& key,
            const std::string& label) {
  std::string valid;
  for (const EnumName& entry : table) {
    if (name == entry.name) return entry.value;
    valid += std::string(valid.empty() ? "" : ", ") + entry.name;
  }
  VGGT_SLAM_THROW_INPUT(label << ": '" << key << "' is '" << name
                              << "'; valid: " << valid);
}

void ReadAggregator(const Json& json,
                    const std::string& label,
                    AggregatorConfig* c) {
  ObjectReader r(json, "aggregator", label);
  r.Read("embed_dim", &c->embed_dim);
  r.Read("depth", &c->depth);
  r.Read("num_heads", &c->num_heads);
  r.Read("mlp_ratio", &c->mlp_ratio);
  r.Read("num_register_tokens", &c->num_register_tokens);
  r.Read("qk_norm", &c->qk_norm);
  r.Read("rope_frequency", &c->rope_frequency);
  r.Read("layer_norm_eps", &c->layer_norm_eps);
  r.Read("layer_scale_init", &c->layer_scale_init);
  r.RejectUnknown();
}

void ReadCamera(const Json& json,
                const std::string& label,
                CameraHeadConfig* c) {
  ObjectReader r(json, "camera_head", label);
  r.Read("enabled", &c->enabled);
  r.Read("trunk_depth", &c->trunk_depth);
  r.Read("num_heads", &c->num_heads);
  r.Read("mlp_ratio", &c->mlp_ratio);
  r.Read("num_iterations", &c->num_iterations);
  r.Read("layer_norm_eps", &c->layer_norm_eps);
  r.Read("adaln_eps", &c->adaln_eps);
  r.RejectUnknown();
}

void ReadDpt(const Json& json,
             const std::string& path,
             const std::string& label,
             DptHeadConfig* c) {
  ObjectReader r(json, path, label);
  r.Read("enabled", &c->enabled);
  r.Read("features", &c->features);
  r.ReadArray("out_channels", &c->out_channels);
  r.ReadArray("intermediate_layers", &c->intermediate_layers);
  r.Read("output_dim", &c->output_dim);
  std::string activation =
      NameOf(kActivations, static_cast<int>(c->activation));
  r.Read("activation", &activation);
  c->activation = static_cast<DptActivation>(
      ValueOf(kActivations, activation, r.Key("activation"), label));
  std::string conf =
      NameOf(kConfActivations, static_cast<int>(c->conf_activation));
  r.Read("conf_activation", &conf);
  c->conf_activation = static_cast<DptConfActivation>(
      ValueOf(kConfActivations, conf, r.Key("conf_activation"), label));
  r.Read("pos_embed", &c->pos_embed);
  r.Read("layer_norm_eps", &c->layer_norm_eps);
  r.RejectUnknown();
}

Json DptToJson(const DptHeadConfig& c) {
  return Json{
      {"enabled", c.enabled},
      {"features", c.features},
      {"out_channels", c.out_channels},
      {"intermediate_layers", c.intermediate_layers},
      {"output_dim", c.output_dim},
      {"activation", NameOf(kActivations, static_cast<int>(c.activation))},
      {"conf_activation",
       NameOf(kConfActivations, static_cast<int>(c.conf_activation))},
      {"pos_embed", c.pos_embed},
      {"layer_norm_eps", c.layer_norm_eps}};
}

}  // namespace

bool VitConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(patch_size > 0, patch_size, "> 0");
  VGGT_SLAM_CHECK_OPTION(image_size > 0 && image_size % patch_size == 0,
                         image_size,
                         "a positive multiple of patch_size");
  VGGT_SLAM_CHECK_OPTION(in_channels > 0, in_channels, "> 0");
  VGGT_SLAM_CHECK_OPTION(embed_dim > 0, embed_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(depth >= 0, depth, ">= 0");
  VGGT_SLAM_CHECK_OPTION(num_heads > 0, num_heads, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      embed_dim % num_heads == 0, embed_dim, "divisible by num_heads");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_register_tokens >= 0, num_register_tokens, ">= 0");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  VGGT_SLAM_CHECK_OPTION(interpolate_offset >= 0, interpolate_offset, ">= 0");
  return true;
}

bool AggregatorConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(embed_dim > 0, embed_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(depth > 0, depth, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_heads > 0, num_heads, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      embed_dim % num_heads == 0, embed_dim, "divisible by num_heads");
  VGGT_SLAM_CHECK_OPTION(rope_frequency >= 0, rope_frequency, ">= 0");
  // 2-D RoPE rotates pairs of the two halves of each head.
  VGGT_SLAM_CHECK_OPTION(
      rope_frequency == 0 || (embed_dim / num_heads) % 4 == 0,
      embed_dim / num_heads,
      "divisible by 4 with 2-D RoPE (head_dim)");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_register_tokens >= 0, num_register_tokens, ">= 0");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  return true;
}

bool CameraHeadConfig::Check(std::string* why) const {
  if (!enabled) return true;
  VGGT_SLAM_CHECK_OPTION(trunk_depth >= 0, trunk_depth, ">= 0");
  VGGT_SLAM_CHECK_OPTION(num_heads > 0, num_heads, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_iterations > 0, num_iterations, "> 0");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  VGGT_SLAM_CHECK_OPTION(adaln_eps > 0, adaln_eps, "> 0");
  return true;
}

bool DptHeadConfig::Check(std::string* why) const {
  if (!enabled) return true;
  // The uv embedding splits features / 2 and every stage's channels in 4.
  VGGT_SLAM_CHECK_OPTION(
      features > 0 && (features / 2) % 4 == 0 && features % 2 == 0,
      features,
      "a positive multiple of 8");
  VGGT_SLAM_CHECK_OPTION(output_dim >= 2, output_dim, ">= 2");
  for (size_t i = 0; i < out_channels.size(); ++i) {
    VGGT_SLAM_CHECK_OPTION(out_channels[i] > 0 && out_channels[i] % 4 == 0,
                           out_channels[i],
                           "a positive multiple of 4");
  }
  for (size_t i = 0; i < intermediate_layers.size(); ++i) {
    VGGT_SLAM_CHECK_OPTION(
        intermediate_layers[i] >= 0, intermediate_layers[i], ">= 0");
  }
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  return true;
}

DptHeadConfig VggtConfig::PointHeadDefaults() {
  DptHeadConfig head;
  head.output_dim = 4;
  head.activation = DptActivation::kInvLog;
  return head;
}

bool VggtConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_NESTED_OPTIONS(patch_embed);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(aggregator);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(camera_head);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(depth_head);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(point_head);
  if (patch_embed.embed_dim != aggregator.embed_dim) {
    return Fail(why, "patch_embed.embed_dim must equal aggregator.embed_dim");
  }
  const int dim_in = 2 * aggregator.embed_dim;
  if (camera_head.enabled && dim_in % camera_head.num_heads != 0) {
    return Fail(why,
                "camera_head.num_heads must divide 2 * aggregator.embed_dim");
  }
  for (const DptHeadConfig* head : {&depth_head, &point_head}) {
    if (!head->enabled) continue;
    for (int layer : head->intermediate_layers) {
      if (layer >= aggregator.depth) {
        return Fail(why,
                    "DPT intermediate_layers must be < aggregator.depth (" +
                        std::to_string(aggregator.depth) + ")");
      }
    }
  }
  return true;
}

VggtConfig ParseVggtConfig(const std::string& json_text,
                           const std::string& label) {
  const Json json = nn::ParseConfigJson(json_text, label);
  VggtConfig config;
  ObjectReader r(json, "", label);
  nn::CheckConfigFormat(&r, kFormat, label);
  r.Read("name", &config.name);
  nn::ReadWeightsInfo(&r, "weights", label, &config.weights);
  if (const Json* j = r.Child("patch_embed")) {
    nn::ReadVitConfig(*j, "patch_embed", label, &config.patch_embed);
  }
  if (const Json* j = r.Child("aggregator")) {
    ReadAggregator(*j, label, &config.aggregator);
  }
  if (const Json* j = r.Child("camera_head")) {
    ReadCamera(*j, label, &config.camera_head);
  }
  if (const Json* j = r.Child("depth_head")) {
    ReadDpt(*j, "depth_head", label, &config.depth_head);
  }
  if (const Json* j = r.Child("point_head")) {
    ReadDpt(*j, "point_head", label, &config.point_head);
  }
  r.ReadStrings("ignored_weight_prefixes", &config.ignored_weight_prefixes);
  r.RejectUnknown();
  std::string why;
  if (!config.Check(&why)) {
    VGGT_SLAM_THROW_INPUT(label << ": invalid model config: " << why);
  }
  return config;
}

VggtConfig LoadVggtConfig(const std::filesystem::path& path) {
  return ParseVggtConfig(nn::ReadConfigFile(path), path.string());
}

std::string VggtConfigToJson(const VggtConfig& c) {
  const AggregatorConfig& a = c.aggregator;
  const CameraHeadConfig& h = c.camera_head;
  Json json{{"format", kFormat},
            {"name", c.name},
            {"weights", nn::WeightsInfoToJson(c.weights)},
            {"patch_embed", nn::VitConfigToJson(c.patch_embed)},
            {"aggregator",
             {{"embed_dim", a.embed_dim},
              {"depth", a.depth},
              {"num_heads", a.num_heads},
              {"mlp_ratio", a.mlp_ratio},
              {"num_register_tokens", a.num_register_tokens},
              {"qk_norm", a.qk_norm},
              {"rope_frequency", a.rope_frequency},
              {"layer_norm_eps", a.layer_norm_eps},
              {"layer_scale_init", a.layer_scale_init}}},
            {"camera_head",
             {{"enabled", h.enabled},
              {"trunk_depth", h.trunk_depth},
              {"num_heads", h.num_heads},
              {"mlp_ratio", h.mlp_ratio},
              {"num_iterations", h.num_iterations},
              {"layer_norm_eps", h.layer_norm_eps},
              {"adaln_eps", h.adaln_eps}}},
            {"depth_head", DptToJson(c.depth_head)},
            {"point_head", DptToJson(c.point_head)},
            {"ignored_weight_prefixes", c.ignored_weight_prefixes}};
  return json.dump(2) + "\n";
}

}  // namespace vggt_slam
