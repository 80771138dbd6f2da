#include "vggt_slam/nn/vggt_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

using Json = nlohmann::json;

Json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

// The shipped tiny config describes exactly the fixture generator's model
// (../shared/fixtures/vggt/vggt_tiny.json).
TEST(VggtConfigTest, TinyConfigMatchesFixtureConstructor) {
  const VggtConfig c = LoadVggtConfig("models/configs/vggt-tiny-test.json");
  const Json ref =
      ReadJson(testing::SharedPath("fixtures/vggt/vggt_tiny.json"));
  const Json& dino = ref["aggregator.patch_embed"];
  EXPECT_EQ(c.patch_embed.embed_dim, dino["embed_dim"].get<int>());
  EXPECT_EQ(c.patch_embed.depth, dino["depth"].get<int>());
  EXPECT_EQ(c.patch_embed.num_heads, dino["num_heads"].get<int>());
  EXPECT_EQ(c.patch_embed.num_register_tokens,
            dino["num_register_tokens"].get<int>());
  EXPECT_EQ(c.patch_embed.image_size, dino["img_size"].get<int>());
  EXPECT_EQ(c.patch_embed.patch_size, dino["patch_size"].get<int>());
  EXPECT_EQ(c.patch_embed.interpolate_antialias,
            dino["interpolate_antialias"].get<bool>());
  EXPECT_EQ(c.patch_embed.interpolate_offset,
            dino["interpolate_offset"].get<double>());
  EXPECT_EQ(c.patch_embed.layer_norm_eps, 1e-6);
  const Json& agg = ref["aggregator"];
  EXPECT_EQ(c.aggregator.embed_dim, agg["embed_dim"].get<int>());
  EXPECT_EQ(c.aggregator.depth, agg["depth"].get<int>());
  EXPECT_EQ(c.aggregator.num_heads, agg["num_heads"].get<int>());
  EXPECT_EQ(c.aggregator.num_register_tokens,
            agg["num_register_tokens"].get<int>());
  EXPECT_EQ(c.aggregator.qk_norm, agg["qk_norm"].get<bool>());
  EXPECT_EQ(c.aggregator.rope_frequency, agg["rope_freq"].get<double>());
  EXPECT_EQ(c.aggregator.mlp_ratio, agg["mlp_ratio"].get<double>());
  const Json& cam = ref["camera_head"];
  EXPECT_EQ(2 * c.aggregator.embed_dim, cam["dim_in"].get<int>());
  EXPECT_EQ(c.camera_head.trunk_depth, cam["trunk_depth"].get<int>());
  EXPECT_EQ(c.camera_head.num_heads, cam["num_heads"].get<int>());
  EXPECT_EQ(c.camera_head.mlp_ratio, cam["mlp_ratio"].get<double>());
  for (const auto& [key, head] : {std::pair{"depth_head", &c.depth_head},
                                  std::pair{"point_head", &c.point_head}}) {
    const Json& dpt = ref[key];
    EXPECT_EQ(head->features, dpt["features"].get<int>()) << key;
    EXPECT_EQ(head->output_dim, dpt["output_dim"].get<int>()) << key;
    EXPECT_EQ(head->pos_embed, dpt["pos_embed"].get<bool>()) << key;
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(head->out_channels[i], dpt["out_channels"][i].get<int>());
      EXPECT_EQ(head->intermediate_layers[i],
                dpt["intermediate_layer_idx"][i].get<int>());
    }
  }
  EXPECT_EQ(c.depth_head.activation, DptActivation::kExp);
  EXPECT_EQ(c.point_head.activation, DptActivation::kInvLog);
  EXPECT_EQ(c.depth_head.conf_activation, DptConfActivation::kExpPlusOne);
}

TEST(VggtConfigTest, RoundTripsThroughJson) {
  VggtConfig config = LoadVggtConfig("models/configs/vggt-tiny-test.json");
  config.point_head.enabled = false;
  config.ignored_weight_prefixes = {"track_head.", "extra."};
  const VggtConfig back = ParseVggtConfig(VggtConfigToJson(config), "text");
  EXPECT_EQ(VggtConfigToJson(back), VggtConfigToJson(config));
  EXPECT_FALSE(back.point_head.enabled);
}

TEST(VggtConfigTest, EmptyObjectIsVggt1b) {
  EXPECT_EQ(VggtConfigToJson(ParseVggtConfig("{}", "empty")),
            VggtConfigToJson(VggtConfig{}));
}

void ExpectInputError(const std::string& json, const std::string& fragment) {
  try {
    ParseVggtConfig(json, "cfg.json");
    ADD_FAILURE() << "accepted " << json;
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos)
        << error.what();
    EXPECT_NE(std::string(error.what()).find("cfg.json"), std::string::npos);
  }
}

TEST(VggtConfigTest, RejectsMalformedConfigsNamingTheKey) {
  ExpectInputError("{", "not valid JSON");
  ExpectInputError(R"({"aggregator": {"embed_dimm": 3}})",
                   "unknown key 'aggregator.embed_dimm'");
  ExpectInputError(R"({"aggregator": {"depth": "24"}})", "aggregator.depth");
  ExpectInputError(R"({"depth_head": {"out_channels": [1, 2]}})",
                   "depth_head.out_channels");
  ExpectInputError(R"({"depth_head": {"activation": "softplus"}})",
                   "valid: exp, inv_log, linear");
  ExpectInputError(R"({"format": "other/2"})", "format");
  ExpectInputError(R"({"aggregator": {"num_heads": 7}})", "divisible");
  ExpectInputError(R"({"patch_embed": {"embed_dim": 512}})",
                   "patch_embed.embed_dim must equal");
  ExpectInputError(
      R"({"point_head": {"intermediate_layers": [4, 11, 17, 24]}})",
      "intermediate_layers must be < aggregator.depth");
}

TEST(VggtConfigTest, MissingFileIsAnInputError) {
  EXPECT_THROW(LoadVggtConfig("no/such/config.json"), InputError);
}

}  // namespace
}  // namespace vggt_slam
