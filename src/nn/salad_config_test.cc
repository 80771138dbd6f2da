#include "vggt_slam/nn/salad_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::string ThrowMessage(const std::string& json_text) {
  try {
    ParseSaladConfig(json_text, "cfg.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(SaladConfigTest, DefaultsAreTheReleasedModel) {
  const SaladConfig config;
  // serizba/salad hubconf.py: DINOv2 ViT-B/14 (768 wide, 12 blocks of 12
  // heads) and SALAD(768, 64, 128, 256): 64 * 128 + 256 = 8448.
  EXPECT_EQ(config.backbone.embed_dim, 768);
  EXPECT_EQ(config.backbone.depth, 12);
  EXPECT_EQ(config.backbone.num_heads, 12);
  EXPECT_EQ(config.backbone.num_register_tokens, 0);
  EXPECT_FALSE(config.backbone.interpolate_antialias);
  EXPECT_DOUBLE_EQ(config.backbone.interpolate_offset, 0.1);
  EXPECT_DOUBLE_EQ(config.backbone.layer_norm_eps, 1e-6);
  EXPECT_EQ(config.descriptor_dim(), 8448);
  EXPECT_EQ(config.aggregator.sinkhorn_iterations, 3);
  EXPECT_EQ(config.input_height, 224);
  EXPECT_EQ(config.input_width, 224);
  std::string why;
  EXPECT_TRUE(config.Check(&why)) << why;
}

TEST(SaladConfigTest, ShippedReleasedConfigEqualsTheDefaults) {
  const auto path =
      testing::SourceDir() / "models/configs/salad-dinov2-b14.json";
  const SaladConfig loaded = LoadSaladConfig(path);
  EXPECT_EQ(ReadJson(path),
            nlohmann::json::parse(SaladConfigToJson(SaladConfig{})));
  EXPECT_EQ(loaded.name, "salad-dinov2-b14");
}

TEST(SaladConfigTest, TinyConfigMatchesTheFixtureConstructor) {
  const SaladConfig config = LoadSaladConfig(
      testing::SourceDir() / "models/configs/salad-tiny-test.json");
  const nlohmann::json fixture =
      ReadJson(testing::SharedPath("fixtures/salad/salad_vpr_tiny.json"));
  const auto& vit = fixture["backbone_vit_ctor"];
  EXPECT_EQ(config.backbone.image_size, vit["img_size"].get<int>());
  EXPECT_EQ(config.backbone.patch_size, vit["patch_size"].get<int>());
  EXPECT_EQ(config.backbone.embed_dim, vit["embed_dim"].get<int>());
  EXPECT_EQ(config.backbone.depth, vit["depth"].get<int>());
  EXPECT_EQ(config.backbone.num_heads, vit["num_heads"].get<int>());
  EXPECT_DOUBLE_EQ(config.backbone.mlp_ratio, vit["mlp_ratio"].get<double>());
  EXPECT_EQ(config.backbone.num_register_tokens,
            vit["num_register_tokens"].get<int>());
  EXPECT_EQ(config.backbone.interpolate_antialias,
            vit["interpolate_antialias"].get<bool>());
  EXPECT_DOUBLE_EQ(config.backbone.interpolate_offset,
                   vit["interpolate_offset"].get<double>());
  const auto& ctor = fixture["ctor"];
  EXPECT_EQ(config.backbone_norm,
            ctor["backbone_config"]["norm_layer"].get<bool>());
  const auto& agg = ctor["agg_config"];
  EXPECT_EQ(config.aggregator.num_channels, agg["num_channels"].get<int>());
  EXPECT_EQ(config.aggregator.num_clusters, agg["num_clusters"].get<int>());
  EXPECT_EQ(config.aggregator.cluster_dim, agg["cluster_dim"].get<int>());
  EXPECT_EQ(config.aggregator.token_dim, agg["token_dim"].get<int>());
  EXPECT_EQ(config.descriptor_dim(), 152);
}

TEST(SaladConfigTest, RoundTripsThroughJson) {
  SaladConfig config;
  config.name = "custom";
  config.backbone.depth = 3;
  config.backbone_norm = false;
  config.aggregator.num_clusters = 7;
  config.input_height = 322;
  config.ignored_weight_prefixes = {"loss_fn."};
  const SaladConfig back =
      ParseSaladConfig(SaladConfigToJson(config), "round trip");
  EXPECT_EQ(SaladConfigToJson(back), SaladConfigToJson(config));
  EXPECT_EQ(back.input_height, 322);
  EXPECT_FALSE(back.backbone_norm);
  EXPECT_EQ(back.ignored_weight_prefixes, std::vector<std::string>{"loss_fn."});
}

TEST(SaladConfigTest, ErrorsNameTheKey) {
  EXPECT_NE(ThrowMessage(R"({"aggregator": {"num_cluster": 3}})")
                .find("unknown key 'aggregator.num_cluster'"),
            std::string::npos);
  EXPECT_NE(ThrowMessage(R"({"input": {"height": "224"}})")
                .find("'input.height' has the wrong type"),
            std::string::npos);
  EXPECT_NE(ThrowMessage(R"({"format": "vggt-slam-model/1"})")
                .find("expected 'vggt-slam-salad/1'"),
            std::string::npos);
  EXPECT_NE(ThrowMessage(R"({"input": {"height": 225}})")
                .find("multiples of the patch size (14)"),
            std::string::npos);
  EXPECT_NE(ThrowMessage(R"({"aggregator": {"num_channels": 64}})")
                .find("num_channels must equal backbone.embed_dim"),
            std::string::npos);
  // 4 x 4 patches cannot feed 64 clusters plus a dustbin of mass n - m.
  EXPECT_NE(ThrowMessage(R"({"input": {"height": 56, "width": 56}})")
                .find("more patches (16) than clusters (64)"),
            std::string::npos);
  EXPECT_NE(ThrowMessage("{").find("not valid JSON"), std::string::npos);
  EXPECT_THROW(LoadSaladConfig("/nonexistent/salad.json"), InputError);
}

}  // namespace
}  // namespace vggt_slam
