#include "vggt_slam/nn/vggt_config.h"

#include "config_json.h"
#include "vggt_slam/util/error.h"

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
  if (patch_size <= 0 || image_size <= 0 || image_size % patch_size != 0) {
    return Fail(why, "image_size must be a positive multiple of patch_size");
  }
  if (in_channels <= 0 || embed_dim <= 0 || depth < 0 || num_heads <= 0) {
    return Fail(why,
                "in_channels, embed_dim, num_heads must be > 0, depth >= 0");
  }
  if (embed_dim % num_heads != 0) {
    return Fail(why, "embed_dim must be divisible by num_heads");
  }
  if (!(mlp_ratio > 0) || num_register_tokens < 0 || !(layer_norm_eps > 0) ||
      interpolate_offset < 0) {
    return Fail(why,
                "mlp_ratio and layer_norm_eps must be > 0, "
                "num_register_tokens and interpolate_offset >= 0");
  }
  return true;
}

bool AggregatorConfig::Check(std::string* why) const {
  if (embed_dim <= 0 || depth <= 0 || num_heads <= 0 ||
      embed_dim % num_heads != 0) {
    return Fail(why,
                "aggregator: embed_dim, depth, num_heads must be > 0 and "
                "embed_dim divisible by num_heads");
  }
  const int head_dim = embed_dim / num_heads;
  if (rope_frequency > 0 && head_dim % 4 != 0) {
    return Fail(why, "aggregator: 2-D RoPE needs head_dim divisible by 4");
  }
  if (!(mlp_ratio > 0) || num_register_tokens < 0 || !(layer_norm_eps > 0) ||
      rope_frequency < 0) {
    return Fail(why,
                "aggregator: mlp_ratio, layer_norm_eps must be > 0, "
                "num_register_tokens and rope_frequency >= 0");
  }
  return true;
}

bool CameraHeadConfig::Check(std::string* why) const {
  if (!enabled) return true;
  if (trunk_depth < 0 || num_heads <= 0 || num_iterations <= 0 ||
      !(mlp_ratio > 0) || !(layer_norm_eps > 0) || !(adaln_eps > 0)) {
    return Fail(why,
                "camera_head: num_heads, num_iterations, mlp_ratio and eps "
                "must be > 0, trunk_depth >= 0");
  }
  return true;
}

bool DptHeadConfig::Check(std::string* why) const {
  if (!enabled) return true;
  if (features <= 0 || features % 2 != 0 || output_dim < 2) {
    return Fail(why,
                "DPT head: features must be a positive even number and "
                "output_dim >= 2");
  }
  for (int c : out_channels) {
    if (c <= 0) return Fail(why, "DPT head: out_channels must be > 0");
  }
  for (int layer : intermediate_layers) {
    if (layer < 0) {
      return Fail(why, "DPT head: intermediate_layers must be >= 0");
    }
  }
  if ((features / 2) % 4 != 0 || out_channels[0] % 4 != 0 ||
      out_channels[1] % 4 != 0 || out_channels[2] % 4 != 0 ||
      out_channels[3] % 4 != 0) {
    return Fail(why,
                "DPT head: the uv embedding needs out_channels and "
                "features/2 divisible by 4");
  }
  if (!(layer_norm_eps > 0)) return Fail(why, "DPT head: eps must be > 0");
  return true;
}

DptHeadConfig VggtConfig::PointHeadDefaults() {
  DptHeadConfig head;
  head.output_dim = 4;
  head.activation = DptActivation::kInvLog;
  return head;
}

bool VggtConfig::Check(std::string* why) const {
  std::string detail;
  if (!patch_embed.Check(&detail)) return Fail(why, "patch_embed: " + detail);
  if (!aggregator.Check(why) || !camera_head.Check(why) ||
      !depth_head.Check(why) || !point_head.Check(why)) {
    return false;
  }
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
