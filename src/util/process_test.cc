#include "vggt_slam/util/process.h"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>

namespace vggt_slam {
namespace {

TEST(ProcessTest, PeakRssGrowsWithTouchedMemory) {
  const size_t before = PeakRssBytes();
  ASSERT_GT(before, 0u);  // Linux reports VmHWM
  constexpr size_t kBytes = 256u << 20;
  const std::unique_ptr<char[]> block(new char[kBytes]);
  std::memset(block.get(), 1, kBytes);  // touched pages count, reserved don't
  const size_t after = PeakRssBytes();
  EXPECT_GE(after, before + kBytes / 2);
  EXPECT_EQ(block[kBytes - 1], 1);
}

}  // namespace
}  // namespace vggt_slam
