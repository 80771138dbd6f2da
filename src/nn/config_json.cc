#include "config_json.h"

#include <fstream>
#include <sstream>

#include "vggt_slam/util/options.h"

namespace vggt_slam::nn {

Json ParseConfigJson(const std::string& json_text, const std::string& label) {
  try {
    return Json::parse(json_text);
  } catch (const Json::parse_error& error) {
    VGGT_SLAM_THROW_INPUT(label << ": not valid JSON (" << error.what() << ")");
  }
}

std::string ReadConfigFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    VGGT_SLAM_THROW_INPUT("cannot read model config " << path.string());
  }
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void CheckConfigFormat(ObjectReader* reader,
                       const std::string& expected,
                       const std::string& label) {
  std::string format = expected;
  reader->Read("format", &format);
  if (format != expected) {
    VGGT_SLAM_THROW_INPUT(label << ": 'format' is '" << format
                                << "'; expected '" << expected << "'");
  }
}

void ReadVitConfig(const Json& json,
                   const std::string& path,
                   const std::string& label,
                   VitConfig* c) {
  ObjectReader r(json, path, label);
  r.Read("image_size", &c->image_size);
  r.Read("patch_size", &c->patch_size);
  r.Read("in_channels", &c->in_channels);
  r.Read("embed_dim", &c->embed_dim);
  r.Read("depth", &c->depth);
  r.Read("num_heads", &c->num_heads);
  r.Read("mlp_ratio", &c->mlp_ratio);
  r.Read("num_register_tokens", &c->num_register_tokens);
  r.Read("layer_scale", &c->layer_scale);
  r.Read("layer_norm_eps", &c->layer_norm_eps);
  r.Read("interpolate_antialias", &c->interpolate_antialias);
  r.Read("interpolate_offset", &c->interpolate_offset);
  r.RejectUnknown();
}

Json VitConfigToJson(const VitConfig& c) {
  return Json{{"image_size", c.image_size},
              {"patch_size", c.patch_size},
              {"in_channels", c.in_channels},
              {"embed_dim", c.embed_dim},
              {"depth", c.depth},
              {"num_heads", c.num_heads},
              {"mlp_ratio", c.mlp_ratio},
              {"num_register_tokens", c.num_register_tokens},
              {"layer_scale", c.layer_scale},
              {"layer_norm_eps", c.layer_norm_eps},
              {"interpolate_antialias", c.interpolate_antialias},
              {"interpolate_offset", c.interpolate_offset}};
}

void ReadClipTextKeys(ObjectReader* reader, ClipTextConfig* c) {
  reader->Read("context_length", &c->context_length);
  reader->Read("vocab_size", &c->vocab_size);
  reader->Read("width", &c->width);
  reader->Read("layers", &c->layers);
  reader->Read("heads", &c->heads);
  reader->Read("mlp_ratio", &c->mlp_ratio);
  reader->Read("layer_norm_eps", &c->layer_norm_eps);
}

Json ClipTextConfigToJson(const ClipTextConfig& c) {
  return Json{{"context_length", c.context_length},
              {"vocab_size", c.vocab_size},
              {"width", c.width},
              {"layers", c.layers},
              {"heads", c.heads},
              {"mlp_ratio", c.mlp_ratio},
              {"layer_norm_eps", c.layer_norm_eps}};
}

}  // namespace vggt_slam::nn

namespace vggt_slam {

bool ClipTextConfig::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(context_length >= 2, context_length, ">= 2");
  VGGT_SLAM_CHECK_OPTION(vocab_size > 0, vocab_size, "> 0");
  VGGT_SLAM_CHECK_OPTION(width > 0, width, "> 0");
  VGGT_SLAM_CHECK_OPTION(layers > 0, layers, "> 0");
  VGGT_SLAM_CHECK_OPTION(
      heads > 0 && width % heads == 0, heads, "> 0 and divide width");
  VGGT_SLAM_CHECK_OPTION(mlp_ratio > 0, mlp_ratio, "> 0");
  VGGT_SLAM_CHECK_OPTION(layer_norm_eps > 0, layer_norm_eps, "> 0");
  return true;
}

}  // namespace vggt_slam
