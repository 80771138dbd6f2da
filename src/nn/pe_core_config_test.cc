#include "vggt_slam/nn/pe_core_config.h"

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
    ParsePeCoreConfig(json, "test.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(PeCoreConfigTest, DefaultIsTheShippedL14Config) {
  EXPECT_EQ(PeCoreConfigToJson(LoadPeCoreConfig(Config("pe-core-l14-336"))),
            PeCoreConfigToJson(PeCoreConfig{}));
  EXPECT_EQ(PeCoreConfigToJson(LoadPeCoreConfigOrDefault({})),
            PeCoreConfigToJson(PeCoreConfig{}));
}

TEST(PeCoreConfigTest, ShippedConfigsRoundTrip) {
  for (const char* name :
       {"pe-core-b16-224", "pe-core-l14-336", "pe-core-tiny-test"}) {
    const PeCoreConfig config = LoadPeCoreConfig(Config(name));
    EXPECT_EQ(config.name, name);
    const std::string json = PeCoreConfigToJson(config);
    EXPECT_EQ(PeCoreConfigToJson(ParsePeCoreConfig(json, name)), json);
  }
  const PeCoreConfig b16 = LoadPeCoreConfig(Config("pe-core-b16-224"));
  EXPECT_EQ(b16.vision.grid_size(), 14);
  EXPECT_EQ(b16.embedding_dim(), 1024);
}

TEST(PeCoreConfigTest, RefusesUnknownKeysAndInconsistentDims) {
  EXPECT_NE(ParseError(R"({"vision": {"widht": 3}})").find("vision.widht"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"format": "vggt-slam-model/1"})").find("format"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"text": {"output_dim": 512}})")
                .find("vision.output_dim (1024) must equal text.output_dim"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"image_size": 300}})")
                .find("vision.image_size must be a positive multiple"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"vision": {"heads": 3}})").find("vision.heads"),
            std::string::npos);
  EXPECT_NE(ParseError(R"({"text": {"layers": "2"}})").find("wrong type"),
            std::string::npos);
}

}  // namespace
}  // namespace vggt_slam
