#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_.empty()) {
      unsetenv(name_);
    } else {
      setenv(name_, old_.c_str(), 1);
    }
  }

 private:
  const char* name_;
  std::string old_;
};

TEST(VggtFilesTest, DefaultWeightsFolderHonoursVggtSlamHome) {
  const auto dir = testing::MakeTempDir("weights_home");
  ScopedEnv env("VGGT_SLAM_HOME", dir.string());
  EXPECT_EQ(DefaultWeightsDir(), dir);
  const VggtConfig config;
  try {
    ResolveVggtWeights({}, config);
    ADD_FAILURE() << "resolved a missing checkpoint";
  } catch (const InputError& error) {
    // Says exactly which file to place where.
    const std::string message = error.what();
    EXPECT_NE(message.find((dir / "vggt-1b.safetensors").string()),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("models/download_vggt.sh"), std::string::npos);
  }
  std::ofstream(dir / "vggt-1b.safetensors") << "x";
  EXPECT_EQ(ResolveVggtWeights({}, config), dir / "vggt-1b.safetensors");
  EXPECT_EQ(ResolveVggtWeights(dir / "vggt-1b.safetensors", config),
            dir / "vggt-1b.safetensors");
  EXPECT_THROW(ResolveVggtWeights(dir / "missing.safetensors", config),
               InputError);
}

TEST(VggtFilesTest, PredictionFileHasTheDocumentedTensors) {
  ImageBatch images;
  images.num_images = 2;
  images.height = 2;
  images.width = 3;
  images.pixels.assign(images.FrameSize() * 2, 0.5f);
  VggtPrediction p;
  p.num_frames = 2;
  p.height = 2;
  p.width = 3;
  p.pose_enc.assign(18, 1.0f);
  p.extrinsic.assign(24, 2.0f);
  p.intrinsic.assign(18, 3.0f);
  p.depth.assign(12, 4.0f);
  p.depth_conf.assign(12, 5.0f);
  const auto path = testing::MakeTempDir("pred") / "p.safetensors";
  WriteVggtPrediction(path, images, p);
  const auto file = SafetensorsFile::Open(path);
  EXPECT_EQ(file->Get("images").shape, (std::vector<int64_t>{2, 3, 2, 3}));
  EXPECT_EQ(file->Get("pose_enc").shape, (std::vector<int64_t>{2, 9}));
  EXPECT_EQ(file->Get("extrinsic").shape, (std::vector<int64_t>{2, 3, 4}));
  EXPECT_EQ(file->Get("intrinsic").shape, (std::vector<int64_t>{2, 3, 3}));
  EXPECT_EQ(file->Get("depth").shape, (std::vector<int64_t>{2, 2, 3, 1}));
  EXPECT_EQ(file->Get("depth_conf").shape, (std::vector<int64_t>{2, 2, 3}));
  EXPECT_FALSE(file->Contains("world_points"));
  const float* depth = reinterpret_cast<const float*>(file->Get("depth").data);
  EXPECT_EQ(depth[11], 4.0f);
}

}  // namespace
}  // namespace vggt_slam
