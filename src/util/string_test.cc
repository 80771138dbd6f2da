#include "vggt_slam/util/string.h"

#include <gtest/gtest.h>

namespace vggt_slam {
namespace {

TEST(SplitFields, DropsRunsOfSeparators) {
  const auto fields = SplitFields("  1.0\t2,3   4\r");
  ASSERT_EQ(fields.size(), 4u);
  EXPECT_EQ(fields[0], "1.0");
  EXPECT_EQ(fields[3], "4");
}

TEST(Split, KeepsEmptyFields) {
  const auto parts = Split("a,,b", ',');
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[1], "");
}

TEST(ParseDouble, AcceptsOnlyWholeNumbers) {
  EXPECT_DOUBLE_EQ(*ParseDouble("1.5e-3"), 1.5e-3);
  EXPECT_DOUBLE_EQ(*ParseDouble("+2"), 2.0);
  EXPECT_FALSE(ParseDouble("1.5x").has_value());
  EXPECT_FALSE(ParseDouble("").has_value());
  EXPECT_FALSE(ParseDouble("nan").has_value());
  EXPECT_FALSE(ParseDouble("abc").has_value());
}

TEST(ParseInt, RejectsFractions) {
  EXPECT_EQ(*ParseInt("42"), 42);
  EXPECT_FALSE(ParseInt("4.2").has_value());
}

TEST(LastNumberInName, ReadsTumAndFrameStyleNames) {
  EXPECT_DOUBLE_EQ(*LastNumberInName("1305031102.175304.png"),
                   1305031102.175304);
  EXPECT_DOUBLE_EQ(*LastNumberInName("rgb/1305031102.175304.png"),
                   1305031102.175304);
  EXPECT_DOUBLE_EQ(*LastNumberInName("frame_0012.jpg"), 12.0);
  EXPECT_DOUBLE_EQ(*LastNumberInName("frame-000123.color.jpg"), 123.0);
  EXPECT_DOUBLE_EQ(*LastNumberInName("cam2_img7_v3.tiff"), 3.0);
  EXPECT_FALSE(LastNumberInName("image.png").has_value());
}

TEST(Trim, RemovesSurroundingWhitespace) {
  EXPECT_EQ(Trim("  a b \n"), "a b");
  EXPECT_EQ(ToLower("TuM"), "tum");
  EXPECT_TRUE(StartsWith("# comment", "#"));
  EXPECT_TRUE(EndsWith("a.png", ".png"));
}

TEST(FormatFixed, RoundsToTheGivenDecimals) {
  EXPECT_EQ(FormatFixed(0.8499, 3), "0.850");
  EXPECT_EQ(FormatFixed(12.0, 1), "12.0");
  EXPECT_EQ(FormatFixed(-0.04, 1), "-0.0");
}

TEST(FormatScientific, KeepsTheMantissaDecimals) {
  EXPECT_EQ(FormatScientific(1.25e-5, 2), "1.25e-05");
  EXPECT_EQ(FormatScientific(123456.0, 2), "1.23e+05");
}

}  // namespace
}  // namespace vggt_slam
