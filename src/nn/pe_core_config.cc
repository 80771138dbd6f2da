#include "vggt_slam/nn/pe_core_config.h"

#include "config_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

using nn::Fail;
using nn::Json;
using nn::ObjectReader;

constexpr const char* kFormat = "vggt-slam-pe-core/1";

}  // namespace

bool PeVisionConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(patch_size > 0, patch_size, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      image_size >= patch_size && image_size % patch_size == 0,
      image_size,
      "a positive multiple of patch_size");
  VGGT_SLAM_CHECK_OPTION(width > 0, width, "> 0");
  VGGT_SLAM_CHECK_OPTION(layers > 0, layers, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      heads > 0 && width % heads == 0, heads, "> 0 and divide width");
  // RoPE rotates pairs within each half of a head (x and y).
  VGGT_SLAM_CHECK_OPTION((width / heads) % 4 == 0,
                         heads,
                         "such that width / heads is a multiple of 4");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(output_dim > 0, output_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      attn_pooler_heads > 0 && width % attn_pooler_heads == 0,
      attn_pooler_heads,
      "> 0 and divide width");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  VGGT_SLAM_CHECK_OPTION(rope_theta > 0, rope_theta, "> 0");
  return true;
}

bool PeTextConfig::Check(std::string* why) const {
  if (!ClipTextConfig::Check(why)) return false;
  VGGT_SLAM_CHECK_OPTION(output_dim > 0, output_dim, "> 0");
  return true;
}

bool PeCoreConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_NESTED_OPTIONS(vision);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(text);
  if (vision.output_dim != text.output_dim) {
    return Fail(why,
                "vision.output_dim (" + std::to_string(vision.output_dim) +
                    ") must equal text.output_dim (" +
                    std::to_string(text.output_dim) + ")");
  }
  return true;
}

PeCoreConfig ParsePeCoreConfig(const std::string& json_text,
                               const std::string& label) {
  const Json json = nn::ParseConfigJson(json_text, label);
  PeCoreConfig config;
  ObjectReader r(json, "", label);
  nn::CheckConfigFormat(&r, kFormat, label);
  r.Read("name", &config.name);
  nn::ReadWeightsInfo(&r, "weights", label, &config.weights);
  if (const Json* j = r.Child("vision")) {
    ObjectReader v(*j, "vision", label);
    PeVisionConfig& c = config.vision;
    v.Read("image_size", &c.image_size);
    v.Read("patch_size", &c.patch_size);
    v.Read("width", &c.width);
    v.Read("layers", &c.layers);
    v.Read("heads", &c.heads);
    v.Read("mlp_ratio", &c.mlp_ratio);
    v.Read("output_dim", &c.output_dim);
    v.Read("use_cls_token", &c.use_cls_token);
    v.Read("attn_pooler_heads", &c.attn_pooler_heads);
    v.Read("layer_norm_eps", &c.layer_norm_eps);
    v.Read("rope_theta", &c.rope_theta);
    v.RejectUnknown();
  }
  if (const Json* j = r.Child("text")) {
    ObjectReader t(*j, "text", label);
    PeTextConfig& c = config.text;
    nn::ReadClipTextKeys(&t, &c);
    t.Read("output_dim", &c.output_dim);
    t.RejectUnknown();
  }
  r.ReadStrings("ignored_weight_prefixes", &config.ignored_weight_prefixes);
  r.RejectUnknown();
  std::string why;
  if (!config.Check(&why)) {
    VGGT_SLAM_THROW_INPUT(label << ": invalid PE-Core model config: " << why);
  }
  return config;
}

PeCoreConfig LoadPeCoreConfig(const std::filesystem::path& path) {
  return ParsePeCoreConfig(nn::ReadConfigFile(path), path.string());
}

PeCoreConfig LoadPeCoreConfigOrDefault(const std::filesystem::path& path) {
  return path.empty() ? PeCoreConfig{} : LoadPeCoreConfig(path);
}

std::string PeCoreConfigToJson(const PeCoreConfig& c) {
  const PeVisionConfig& v = c.vision;
  Json text = nn::ClipTextConfigToJson(c.text);
  text["output_dim"] = c.text.output_dim;
  const Json json{{"format", kFormat},
                  {"name", c.name},
                  {"weights", nn::WeightsInfoToJson(c.weights)},
                  {"vision",
                   {{"image_size", v.image_size},
                    {"patch_size", v.patch_size},
                    {"width", v.width},
                    {"layers", v.layers},
                    {"heads", v.heads},
                    {"mlp_ratio", v.mlp_ratio},
                    {"output_dim", v.output_dim},
                    {"use_cls_token", v.use_cls_token},
                    {"attn_pooler_heads", v.attn_pooler_heads},
                    {"layer_norm_eps", v.layer_norm_eps},
                    {"rope_theta", v.rope_theta}}},
                  {"text", text},
                  {"ignored_weight_prefixes", c.ignored_weight_prefixes}};
  return json.dump(2) + "\n";
}

}  // namespace vggt_slam
