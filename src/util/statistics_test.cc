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

}  // namespace
}  // namespace vggt_slam
