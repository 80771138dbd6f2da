#include "vggt_slam/nn/sam3_config.h"

#include <algorithm>

#include "config_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

using nn::Json;
using nn::ObjectReader;

constexpr const char* kFormat = "vggt-slam-sam3/1";

std::string ListText(const std::vector<int>& values) {
  std::string text = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    text += (i ? ", " : "") + std::to_string(values[i]);
  }
  return text + "]";
}

// A JSON array of integers of any length.
void ReadInts(const Json* json,
              const std::string& key,
              const std::string& label,
              std::vector<int>* values) {
  if (!json) return;
  if (!json->is_array()) {
    VGGT_SLAM_THROW_INPUT(label << ": '" << key
                                << "' must be an array of integers");
  }
  values->clear();
  for (const Json& item : *json) {
    if (!item.is_number_integer()) {
      VGGT_SLAM_THROW_INPUT(label << ": '" << key << "' must hold integers");
    }
    values->push_back(item.get<int>());
  }
}

}  // namespace

bool Sam3VisionConfig::IsGlobal(int block) const {
  return std::find(global_blocks.begin(), global_blocks.end(), block) !=
         global_blocks.end();
}

bool Sam3VisionConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(patch_size > 0, patch_size, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      image_size >= patch_size && image_size % patch_size == 0,
      image_size,
      "a positive multiple of patch_size");
  VGGT_SLAM_CHECK_OPTION(pretrain_image_size >= patch_size &&
                             pretrain_image_size % patch_size == 0,
                         pretrain_image_size,
                         "a positive multiple of patch_size");
  // The neck upsamples to width / 4 channels.
  VGGT_SLAM_CHECK_OPTION(
      width > 0 && width % 4 == 0, width, "> 0 and a multiple of 4");
  VGGT_SLAM_CHECK_OPTION(layers > 0, layers, "> 0");
  // Axial RoPE: a quarter of each head's channel pairs per axis.
  VGGT_SLAM_CHECK_OPTION(
      heads > 0 && width % heads == 0 && (width / heads) % 4 == 0,
      heads,
      "> 0, dividing width into heads of a multiple of 4");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(window_size > 0, window_size, "> 0");
  std::vector<int> sorted = global_blocks;
  std::sort(sorted.begin(), sorted.end());
  const bool in_range =
      sorted.empty() || (sorted.front() >= 0 && sorted.back() < layers);
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !sorted.empty() && in_range &&
          std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end() &&
          sorted.back() == layers - 1,
      "global_blocks",
      ListText(global_blocks),
      "distinct block indices in [0, layers) including the last block");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  VGGT_SLAM_CHECK_OPTION(rope_theta > 0, rope_theta, "> 0");
  return true;
}

bool Sam3DetectorConfig::Check(std::string* why) const {
  // Sine position encodings split d_model into x and y halves of sin/cos
  // pairs; the pixel decoder's GroupNorm has 8 groups.
  VGGT_SLAM_CHECK_OPTION(
      d_model > 0 && d_model % 8 == 0, d_model, "> 0 and a multiple of 8");
  VGGT_SLAM_CHECK_OPTION(
      heads > 0 && d_model % heads == 0, heads, "> 0 and divide d_model");
  VGGT_SLAM_CHECK_OPTION(ffn_dim > 0, ffn_dim, "> 0");
  VGGT_SLAM_CHECK_OPTION(encoder_layers > 0, encoder_layers, "> 0");
  VGGT_SLAM_CHECK_OPTION(decoder_layers > 0, decoder_layers, "> 0");
  VGGT_SLAM_CHECK_OPTION(geometry_layers > 0, geometry_layers, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_queries > 0, num_queries, "> 0");
  VGGT_SLAM_CHECK_OPTION(scoring_hidden_dim > 0, scoring_hidden_dim, "> 0");
  return true;
}

bool Sam3Config::Check(std::string* why) const {
  VGGT_SLAM_CHECK_NESTED_OPTIONS(vision);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(text);
  VGGT_SLAM_CHECK_NESTED_OPTIONS(detector);
  return true;
}

Sam3Config ParseSam3Config(const std::string& json_text,
                           const std::string& label) {
  const Json json = nn::ParseConfigJson(json_text, label);
  Sam3Config config;
  ObjectReader r(json, "", label);
  nn::CheckConfigFormat(&r, kFormat, label);
  r.Read("name", &config.name);
  nn::ReadWeightsInfo(&r, "weights", label, &config.weights);
  if (const Json* j = r.Child("vision")) {
    ObjectReader v(*j, "vision", label);
    Sam3VisionConfig& c = config.vision;
    v.Read("image_size", &c.image_size);
    v.Read("patch_size", &c.patch_size);
    v.Read("width", &c.width);
    v.Read("layers", &c.layers);
    v.Read("heads", &c.heads);
    v.Read("mlp_ratio", &c.mlp_ratio);
    v.Read("pretrain_image_size", &c.pretrain_image_size);
    v.Read("window_size", &c.window_size);
    ReadInts(v.Child("global_blocks"),
             v.Key("global_blocks"),
             label,
             &c.global_blocks);
    v.Read("layer_norm_eps", &c.layer_norm_eps);
    v.Read("rope_theta", &c.rope_theta);
    v.RejectUnknown();
  }
  if (const Json* j = r.Child("text")) {
    ObjectReader t(*j, "text", label);
    nn::ReadClipTextKeys(&t, &config.text);
    t.RejectUnknown();
  }
  if (const Json* j = r.Child("detector")) {
    ObjectReader d(*j, "detector", label);
    Sam3DetectorConfig& c = config.detector;
    d.Read("d_model", &c.d_model);
    d.Read("heads", &c.heads);
    d.Read("ffn_dim", &c.ffn_dim);
    d.Read("encoder_layers", &c.encoder_layers);
    d.Read("decoder_layers", &c.decoder_layers);
    d.Read("geometry_layers", &c.geometry_layers);
    d.Read("num_queries", &c.num_queries);
    d.Read("scoring_hidden_dim", &c.scoring_hidden_dim);
    d.RejectUnknown();
  }
  r.ReadStrings("ignored_weight_prefixes", &config.ignored_weight_prefixes);
  r.RejectUnknown();
  std::string why;
  if (!config.Check(&why)) {
    VGGT_SLAM_THROW_INPUT(label << ": invalid SAM 3 model config: " << why);
  }
  return config;
}

Sam3Config LoadSam3Config(const std::filesystem::path& path) {
  return ParseSam3Config(nn::ReadConfigFile(path), path.string());
}

Sam3Config LoadSam3ConfigOrDefault(const std::filesystem::path& path) {
  return path.empty() ? Sam3Config{} : LoadSam3Config(path);
}

std::string Sam3ConfigToJson(const Sam3Config& c) {
  const Sam3VisionConfig& v = c.vision;
  const Sam3DetectorConfig& d = c.detector;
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
                    {"pretrain_image_size", v.pretrain_image_size},
                    {"window_size", v.window_size},
                    {"global_blocks", v.global_blocks},
                    {"layer_norm_eps", v.layer_norm_eps},
                    {"rope_theta", v.rope_theta}}},
                  {"text", nn::ClipTextConfigToJson(c.text)},
                  {"detector",
                   {{"d_model", d.d_model},
                    {"heads", d.heads},
                    {"ffn_dim", d.ffn_dim},
                    {"encoder_layers", d.encoder_layers},
                    {"decoder_layers", d.decoder_layers},
                    {"geometry_layers", d.geometry_layers},
                    {"num_queries", d.num_queries},
                    {"scoring_hidden_dim", d.scoring_hidden_dim}}},
                  {"ignored_weight_prefixes", c.ignored_weight_prefixes}};
  return json.dump(2) + "\n";
}

}  // namespace vggt_slam
