#include "vggt_slam/util/statistics.h"

#include <gtest/gtest.h>

#include <vector>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

TEST(MedianTest, OddCountIsTheMiddleValue) {
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({5.0}), 5.0);
}

TEST(MedianTest, EvenCountIsTheMeanOfTheTwoMiddleValuesAsNumpy) {
  // numpy.median([4, 1, 3, 2]) == 2.5
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_EQ(Median({1.0, 10.0}), 5.5);
}

TEST(MedianTest, EmptyIsAnInternalError) {
  EXPECT_THROW(Median({}), InternalError);
}

TEST(PercentileTest, InterpolatesLinearlyAsNumpy) {
  // numpy.percentile([1, 2, 3, 4], 40) == 2.2
  std::vector<double> values = {4.0, 1.0, 3.0, 2.0};
  EXPECT_NEAR(PercentileInPlace(&values, 40.0), 2.2, 1e-12);
  std::vector<float> floats = {4.0f, 1.0f, 3.0f, 2.0f};
  EXPECT_EQ(PercentileInPlace(&floats, 0.0), 1.0);
  EXPECT_EQ(PercentileInPlace(&floats, 100.0), 4.0);
  EXPECT_EQ(PercentileInPlace(&floats, 50.0), 2.5);
}

TEST(PercentileTest, RejectsEmptyInputAndPercentOutsideTheRange) {
  std::vector<double> empty;
  EXPECT_THROW(PercentileInPlace(&empty, 50.0), InternalError);
  std::vector<double> values = {1.0};
  EXPECT_THROW(PercentileInPlace(&values, 101.0), InternalError);
  EXPECT_THROW(PercentileInPlace(&values, -1.0), InternalError);
}

double PercentileOf(std::vector<double> values, double percent) {
  return PercentileInPlace(&values, percent);
}

// numpy.percentile's default ("linear") definition worked by hand: the
// sorted values at position p / 100 * (n - 1), interpolated.
// [1, 2, 3, 4] at 75: position 2.25 -> 3 + 0.25 * (4 - 3) = 3.25; with ties
// [1, 1, 2, 2, 2, 2]: position 3.75 between two 2s -> 2; [1, 3, 3, 3, 5]:
// position 3 exactly -> 3.
TEST(StatisticsTest, LinearInterpolationWithTies) {
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{4, 1, 3, 2}, 75.0), 3.25);
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{1, 1, 2, 2, 2, 2}, 75.0),
                   2.0);
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{5, 1, 3, 3, 3}, 75.0), 3.0);
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{7}, 75.0), 7.0);
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{0, 10}, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(PercentileOf(std::vector<double>{0, 10}, 100.0), 10.0);
  // 33 values (the tiny model's ratios): position 0.75 * 32 = 24 exactly.
  std::vector<double> ramp;
  for (int i = 0; i < 33; ++i) ramp.push_back(32 - i);
  EXPECT_DOUBLE_EQ(PercentileOf(ramp, 75.0), 24.0);
}

// The released rule keeps every value tied at the cut: for
// [1, 2, 2, 2, 2, 2, 2, 4] the 75th percentile is position 5.25 between two
// 2s = 2, so all seven values >= 2 are kept: (6 * 2 + 4) / 7 = 16 / 7, not
// the top quarter's (4 + 2) / 2 = 3.
TEST(StatisticsTest, MeanAtOrAboveKeepsTies) {
  EXPECT_DOUBLE_EQ(MeanAtOrAbovePercentile(
                       std::vector<double>{2, 1, 2, 2, 4, 2, 2, 2}, 75.0),
                   16.0 / 7.0);
  // No tie: [1, 2, 3, 4] cuts at 3.25, keeps only 4.
  EXPECT_DOUBLE_EQ(
      MeanAtOrAbovePercentile(std::vector<double>{1, 2, 3, 4}, 75.0), 4.0);
  // All equal: all kept.
  EXPECT_DOUBLE_EQ(
      MeanAtOrAbovePercentile(std::vector<double>{0.5, 0.5, 0.5}, 75.0), 0.5);
}

}  // namespace
}  // namespace vggt_slam
