#include "run_plan.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "vggt_slam/pipeline/submap_assembler.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using testing::Contains;
using testing::InputErrorOf;

RunPlan MakePlan(int num_keyframes, int submap_size) {
  RunPlan plan;
  for (int i = 0; i < num_keyframes; ++i) {
    plan.keyframes.push_back({3 * i,
                              "frame-" + std::to_string(3 * i) + ".png",
                              "/data/frame-" + std::to_string(3 * i) + ".png",
                              0.1 * i,
                              640,
                              480});
  }
  plan.submaps = GroupKeyframesIntoSubmaps(num_keyframes, submap_size);
  plan.num_frames_read = 3 * num_keyframes;
  plan.unreadable = {"/data/bad.png: not an image"};
  return plan;
}

TEST(RunPlan, RoundTripsAndStatesTheStageDependencies) {
  const RunPlan plan = MakePlan(11, 4);
  const fs::path path = RunPlanPath(testing::MakeTempDir("run_plan"));
  EXPECT_EQ(path.filename(), "plan.json");
  WriteRunPlan(path, plan);
  const RunPlan read = ReadRunPlan(path);
  ASSERT_EQ(read.keyframes.size(), 11u);
  EXPECT_EQ(read.keyframes[4].input_index, 12);
  EXPECT_EQ(read.keyframes[4].name, "frame-12.png");
  EXPECT_EQ(read.keyframes[4].path, "/data/frame-12.png");
  EXPECT_EQ(read.keyframes[4].timestamp_s, 0.4);
  EXPECT_EQ(read.keyframes[4].height, 480);
  EXPECT_EQ(read.submaps, plan.submaps);
  EXPECT_EQ(read.num_frames_read, 33);
  EXPECT_EQ(read.unreadable, plan.unreadable);
  const nlohmann::json json = nlohmann::json::parse(ReadTextFile(path));
  EXPECT_EQ(json["num_submaps"], plan.submaps.size());
  ASSERT_EQ(json["stages"].size(), 3u);
  EXPECT_EQ(json["stages"][1]["stage"], "verify");
  EXPECT_TRUE(Contains(json["stages"][1]["needs"].get<std::string>(),
                       "predict, every submap"));
}

TEST(RunPlan, MissingOrBrokenPlansAreRefused) {
  const fs::path dir = testing::MakeTempDir("run_plan_bad");
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRunPlan(RunPlanPath(dir)); }),
                       "run --stage plan first"));
  RunPlan plan = MakePlan(9, 4);
  plan.submaps[1][0] = 0;  // does not start on the overlap frame
  WriteRunPlan(RunPlanPath(dir), plan);
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRunPlan(RunPlanPath(dir)); }),
                       "submap 1 is broken"));
  plan = MakePlan(9, 4);
  plan.keyframes.pop_back();  // a submap names a keyframe that is not there
  WriteRunPlan(RunPlanPath(dir), plan);
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRunPlan(RunPlanPath(dir)); }),
                       "do not cover the keyframes"));
  std::ofstream(RunPlanPath(dir)) << "{}";
  EXPECT_TRUE(Contains(InputErrorOf([&] { ReadRunPlan(RunPlanPath(dir)); }),
                       "not a vggt-slam-plan/1 file"));
}

}  // namespace
}  // namespace vggt_slam
