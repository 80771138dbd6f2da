#include "vggt_slam/sim/noise.h"

#include <gtest/gtest.h>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

TEST(SimNoiseOptionsTest, NoneIsNoiseFreeAndValid) {
  const SimNoiseOptions none = SimNoiseOptions::None();
  EXPECT_TRUE(none.IsNoiseFree());
  EXPECT_TRUE(none.Check(nullptr));
  EXPECT_EQ(none.preset, "none");
}

TEST(SimNoiseOptionsTest, VggtHasEveryErrorTermAndIsValid) {
  const SimNoiseOptions vggt = SimNoiseOptions::Vggt();
  EXPECT_FALSE(vggt.IsNoiseFree());
  std::string why;
  EXPECT_TRUE(vggt.Check(&why)) << why;
  EXPECT_EQ(vggt.preset, "vggt");
  EXPECT_GT(vggt.focal_log_sigma, 0.0);
  EXPECT_GT(vggt.rotation_step_sigma_deg, 0.0);
  EXPECT_GT(vggt.translation_step_sigma, 0.0);
  EXPECT_GT(vggt.depth_pixel_log_sigma, 0.0);
  EXPECT_GT(vggt.depth_outlier_fraction, 0.0);
}

TEST(SimNoiseOptionsTest, FromPresetParsesNamesCaseInsensitively) {
  EXPECT_EQ(SimNoiseOptions::FromPreset("VGGT", "--noise").preset, "vggt");
  EXPECT_TRUE(SimNoiseOptions::FromPreset("none", "--noise").IsNoiseFree());
  try {
    SimNoiseOptions::FromPreset("loud", "--noise");
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("--noise"), std::string::npos) << message;
    EXPECT_NE(message.find("none, vggt"), std::string::npos) << message;
  }
}

TEST(SimNoiseOptionsTest, CheckRejectsBadValues) {
  std::string why;
  SimNoiseOptions noise = SimNoiseOptions::Vggt();
  noise.focal_log_sigma = -0.1;
  EXPECT_FALSE(noise.Check(&why));
  EXPECT_NE(why.find("focal_log_sigma"), std::string::npos) << why;
  noise = SimNoiseOptions::Vggt();
  noise.depth_outlier_fraction = 1.5;
  EXPECT_FALSE(noise.Check(&why));
  EXPECT_NE(why.find("depth_outlier_fraction"), std::string::npos) << why;
  noise = SimNoiseOptions::Vggt();
  noise.depth_field_cells_x = 0;
  EXPECT_FALSE(noise.Check(&why));
  noise = SimNoiseOptions::Vggt();
  noise.confidence_error_log_scale = 0.0;
  EXPECT_FALSE(noise.Check(&why));
}

}  // namespace
}  // namespace vggt_slam
