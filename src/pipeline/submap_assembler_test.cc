#include "vggt_slam/pipeline/submap_assembler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace vggt_slam {
namespace {

// METHOD.md §3 written out directly: submap j holds keyframes
// j*size .. min((j+1)*size, n-1), for every start below n - 1.
std::vector<std::vector<int>> Reference(int n, int size) {
  std::vector<std::vector<int>> submaps;
  for (int start = 0; start < n - 1; start += size) {
    std::vector<int> submap;
    for (int k = start; k <= std::min(start + size, n - 1); ++k) {
      submap.push_back(k);
    }
    submaps.push_back(submap);
  }
  return submaps;
}

TEST(SubmapAssembler, MatchesTheRuleOfMethodSection3) {
  for (int size : {1, 2, 3, 16, 32}) {
    for (int n = 0; n <= 70; ++n) {
      EXPECT_EQ(GroupKeyframesIntoSubmaps(n, size), Reference(n, size))
          << n << " keyframes, submap_size " << size;
    }
  }
}

TEST(SubmapAssembler, ExamplesWithTheDefaultSize) {
  const auto seventeen = GroupKeyframesIntoSubmaps(17, 16);
  ASSERT_EQ(seventeen.size(), 1u);
  EXPECT_EQ(seventeen[0].size(), 17u);
  const auto eighteen = GroupKeyframesIntoSubmaps(18, 16);
  ASSERT_EQ(eighteen.size(), 2u);
  EXPECT_EQ(eighteen[1], (std::vector<int>{16, 17}));
  EXPECT_TRUE(GroupKeyframesIntoSubmaps(1, 16).empty());
  EXPECT_EQ(GroupKeyframesIntoSubmaps(2, 16),
            (std::vector<std::vector<int>>{{0, 1}}));
}

TEST(SubmapAssembler, EmitsAsSoonAsASubmapIsFullAndKeepsTheOverlap) {
  SubmapAssembler<std::string> assembler(2);
  EXPECT_FALSE(assembler.Add("a"));
  EXPECT_FALSE(assembler.Add("b"));
  const auto first = assembler.Add("c");
  ASSERT_TRUE(first);
  EXPECT_EQ(*first, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(assembler.pending(), (std::vector<std::string>{"c"}));
  EXPECT_FALSE(assembler.Add("d"));
  const auto last = assembler.Finish();
  ASSERT_TRUE(last);
  EXPECT_EQ(*last, (std::vector<std::string>{"c", "d"}));
  // Only the overlap frame is left: nothing more to emit.
  EXPECT_FALSE(assembler.Finish());
}

TEST(SubmapAssembler, RejectsANonPositiveSize) {
  EXPECT_THROW(SubmapAssembler<int>(0), InputError);
}

}  // namespace
}  // namespace vggt_slam
