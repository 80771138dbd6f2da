// VGGT_SLAM_CHECK_OPTION and VGGT_SLAM_CHECK_NESTED_OPTIONS (header only).
#include "vggt_slam/util/options.h"

#include <gtest/gtest.h>

#include <string>

namespace vggt_slam {
namespace {

enum class Mode { kA, kB };

struct InnerOptions {
  double ratio = 0.5;  // in (0, 1)
  bool Check(std::string* why) const {
    VGGT_SLAM_CHECK_OPTION(ratio > 0.0 && ratio < 1.0, ratio, "in (0, 1)");
    return true;
  }
};

struct OuterOptions {
  int count = 1;         // >= 1
  bool enabled = true;   // must be true
  Mode mode = Mode::kA;  // must be kA
  InnerOptions inner;
  bool Check(std::string* why) const {
    VGGT_SLAM_CHECK_OPTION(count >= 1, count, ">= 1");
    VGGT_SLAM_CHECK_OPTION(enabled, enabled, "true");
    VGGT_SLAM_CHECK_OPTION(mode == Mode::kA, mode, "kA");
    VGGT_SLAM_CHECK_NESTED_OPTIONS(inner);
    return true;
  }
};

TEST(CheckOptionTest, ValidOptionsPassAndLeaveWhyAlone) {
  std::string why = "untouched";
  EXPECT_TRUE(OuterOptions().Check(&why));
  EXPECT_EQ(why, "untouched");
  EXPECT_TRUE(OuterOptions().Check(nullptr));
}

TEST(CheckOptionTest, NamesTheOptionWhatIsAllowedAndTheBadValue) {
  OuterOptions options;
  options.count = -3;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_EQ(why, "count must be >= 1 (got -3)");
  EXPECT_FALSE(options.Check(nullptr));

  options = OuterOptions();
  options.enabled = false;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_EQ(why, "enabled must be true (got false)");

  options = OuterOptions();
  options.mode = Mode::kB;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_EQ(why, "mode must be kA (got 1)");
}

TEST(CheckOptionTest, NamedVariantUsesTheGivenNameAndEvaluatesLazily) {
  const auto check = [](const int* limit, std::string* why) {
    VGGT_SLAM_CHECK_OPTION_NAMED(
        limit == nullptr || *limit > 0, "--limit", *limit, "> 0");
    return true;
  };
  std::string why;
  EXPECT_TRUE(check(nullptr, &why));  // *limit never read
  const int bad = 0;
  EXPECT_FALSE(check(&bad, &why));
  EXPECT_EQ(why, "--limit must be > 0 (got 0)");
}

TEST(CheckOptionTest, NestedOptionsArePrefixedWithTheMemberName) {
  OuterOptions options;
  options.inner.ratio = 1.5;
  std::string why;
  EXPECT_FALSE(options.Check(&why));
  EXPECT_EQ(why, "inner.ratio must be in (0, 1) (got 1.5)");
}

}  // namespace
}  // namespace vggt_slam
