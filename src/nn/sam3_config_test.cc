#include "vggt_slam/nn/sam3_config.h"

#include <gtest/gtest.h>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

std::filesystem::path Config(const std::string& name) {
  return testing::SourceDir() / "models/configs" / (name + ".json");
}

std::string ParseError(const std::string& json) {
  try {
    ParseSam3Config(json, "test.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(Sam3ConfigTest, DefaultIsTheShippedReleasedConfig) {
  EXPECT_EQ(Sam3ConfigToJson(LoadSam3Config(Config("sam3"))),
            Sam3ConfigToJson(Sam3Config{}));
  EXPECT_EQ(Sam3ConfigToJson(LoadSam3ConfigOrDefault({})),
            Sam3ConfigToJson(Sam3Config{}));
  const Sam3Config released;
  EXPECT_EQ(released.vision.grid_size(), 72);
  EXPECT_EQ(released.vision.pretrain_grid_size(), 24);
  EXPECT_TRUE(released.vision.IsGlobal(31));
  EXPECT_FALSE(released.vision.IsGlobal(30));
}

TEST(Sam3ConfigTest, ShippedConfigsRoundTrip) {
  for (const char* name : {"sam3", "sam3-tiny-test"}) {
    const Sam3Config config = LoadSam3Config(Config(name));
    EXPECT_EQ(config.name, name);
    const std::string json = Sam3ConfigToJson(config);
    EXPECT_EQ(Sam3ConfigToJson(ParseSam3Config(json, name)), json);
  }
  const Sam3Config tiny = LoadSam3Config(Config("sam3-tiny-test"));
  EXPECT_EQ(tiny.vision.grid_size(), 12);
  EXPECT_EQ(tiny.vision.global_blocks, (std::vector<int>{1, 3}));
}

TEST(Sam3ConfigTest, RefusesUnknownKeysAndInconsistentSizes) {
  EXPECT_NE(
      ParseError(R"({"detector": {"dmodel": 3}})").find("detector.dmodel"),
      std::string::npos);
  EXPECT_NE(ParseError(R"({"format": "vggt-slam-pe-core/1"})").find("format"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"image_size": 1000}})")
                .find("vision.image_size must be a positive multiple"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"global_blocks": [7, 7, 31]}})")
                .find("vision.global_blocks"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"global_blocks": [7, 15]}})")
                .find("including the last block"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"global_blocks": [1, "x"]}})")
                .find("must hold integers"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"heads": 3}})").find("vision.heads"),
            std::string::npos);
  EXPECT_NE(
      ParseError(R"({"detector": {"d_model": 36}})").find("detector.d_model"),
      std::string::npos);
  EXPECT_NE(ParseError(R"({"text": {"layers": "2"}})").find("wrong type"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
