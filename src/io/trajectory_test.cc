#include "vggt_slam/io/trajectory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {
using testing::InputErrorOf;
namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path WriteText(const std::string& name, const std::string& text) {
  const fs::path path = testing::MakeTempDir("trajectory") / name;
  std::ofstream(path) << text;
  return path;
}

// The message of the InputError that `read` throws (empty if none).
TEST(TumTrajectory, ReadsTheFr1XyzGroundTruthAsWritten) {
  const fs::path path =
      testing::SharedPath("data/evo_test_data/freiburg1_xyz-groundtruth.txt");
  ReadWarnings warnings;
  const Trajectory trajectory = ReadTumTrajectory(path, &warnings);
  EXPECT_TRUE(warnings.empty());
  ASSERT_EQ(trajectory.size(), 3000u);  // 3003 lines, 3 of them comments
  EXPECT_DOUBLE_EQ(trajectory.timestamps_s.front(), 1305031098.6659);
  EXPECT_DOUBLE_EQ(trajectory.timestamps_s.back(), 1305031128.7555);
  const Rigid3d& first = trajectory.world_from_cam.front();
  EXPECT_TRUE(
      first.translation().isApprox(Eigen::Vector3d(1.3563, 0.6305, 1.6380)));
  // File quaternion (x y z w) = 0.6132 0.5962 -0.3311 -0.3986, up to sign.
  const Eigen::Quaterniond q(first.linear());
  const Eigen::Vector4d file_q =
      Eigen::Vector4d(0.6132, 0.5962, -0.3311, -0.3986).normalized();
  EXPECT_NEAR(std::abs(q.coeffs().dot(file_q)), 1.0, 1e-12);
}

TEST(TumTrajectory, AcceptsCommentsBlankLinesTabsAndCommas) {
  const fs::path path = WriteText("mixed.txt",
                                  "# header\n\n"
                                  "1.0\t0 0 0\t0 0 0 1\n"
                                  "  # indented comment\n"
                                  "2.0,1,2,3,0,0,0,1\r\n");
  const Trajectory trajectory = ReadTumTrajectory(path);
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_EQ(trajectory.world_from_cam[1].translation(),
            Eigen::Vector3d(1, 2, 3));
}

TEST(TumTrajectory, NormalisesNearlyUnitQuaternions) {
  // Norm 1.0008: inside the 1e-3 tolerance.
  const fs::path path = WriteText("near_unit.txt", "1 0 0 0 0 0 0 1.0008\n");
  const Trajectory trajectory = ReadTumTrajectory(path);
  EXPECT_TRUE(trajectory.world_from_cam[0].linear().isIdentity(1e-15));
}

TEST(TumTrajectory, RejectsANonNumericFieldNamingFileLineAndColumn) {
  const fs::path path =
      WriteText("bad.txt", "1 0 0 0 0 0 0 1\n2 0 zero 0 0 0 0 1\n");
  const std::string message = InputErrorOf([&] { ReadTumTrajectory(path); });
  EXPECT_THAT(message,
              HasSubstr(path.string() +
                        ":2: column 3 ('zero') is not a finite number"));
}

TEST(TumTrajectory, RejectsInfinity) {
  const fs::path path = WriteText("inf.txt", "1 inf 0 0 0 0 0 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadTumTrajectory(path); }),
              HasSubstr(":1: column 2 ('inf') is not a finite number"));
}

TEST(TumTrajectory, RejectsAWrongColumnCount) {
  const fs::path path =
      WriteText("short.txt", "# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n");
  EXPECT_THAT(
      InputErrorOf([&] { ReadTumTrajectory(path); }),
      HasSubstr(path.string() +
                ":3: expected 8 columns (t tx ty tz qx qy qz qw), found 7"));
}

TEST(TumTrajectory, RejectsZeroAndNonUnitQuaternions) {
  const fs::path zero = WriteText("zero.txt", "1 0 0 0 0 0 0 0\n");
  EXPECT_THAT(InputErrorOf([&] { ReadTumTrajectory(zero); }),
              HasSubstr(zero.string() + ":1: zero quaternion"));
  const fs::path scaled =
      WriteText("scaled.txt", "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 0.998\n");
  EXPECT_THAT(
      InputErrorOf([&] { ReadTumTrajectory(scaled); }),
      HasSubstr(scaled.string() + ":2: quaternion norm 0.998 is not 1"));
}

TEST(TumTrajectory, SortsUnsortedLinesWithAWarning) {
  const fs::path path = WriteText("unsorted.txt",
                                  "1 1 0 0 0 0 0 1\n"
                                  "3 3 0 0 0 0 0 1\n"
                                  "2 2 0 0 0 0 0 1\n");
  ReadWarnings warnings;
  const Trajectory trajectory = ReadTumTrajectory(path, &warnings);
  EXPECT_EQ(trajectory.timestamps_s, (std::vector<double>{1, 2, 3}));
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(trajectory.world_from_cam[i].translation().x(),
              trajectory.timestamps_s[i]);
  }
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(
      warnings[0],
      HasSubstr(path.string() + ":3: timestamp 2.000000 goes back in time"));
}

TEST(TumTrajectory, KeepsTheFirstOfDuplicateStampsWithAWarning) {
  const fs::path path = WriteText("duplicates.txt",
                                  "1 1 0 0 0 0 0 1\n"
                                  "2 2 0 0 0 0 0 1\n"
                                  "2 9 0 0 0 0 0 1\n"
                                  "3 3 0 0 0 0 0 1\n");
  ReadWarnings warnings;
  const Trajectory trajectory = ReadTumTrajectory(path, &warnings);
  EXPECT_EQ(trajectory.timestamps_s, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(trajectory.world_from_cam[1].translation().x(), 2.0);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(
      warnings[0],
      HasSubstr(path.string() + ":3 repeats timestamp 2.000000; dropped 1"));
}

TEST(TumTrajectory, RejectsAFileWithoutPoses) {
  const fs::path path = WriteText("empty.txt", "# nothing\n");
  EXPECT_THAT(InputErrorOf([&] { ReadTumTrajectory(path); }),
              HasSubstr("no poses found"));
  EXPECT_THAT(InputErrorOf([&] {
                ReadTumTrajectory(path.parent_path() / "missing.txt");
              }),
              HasSubstr("does not exist"));
}

TEST(KittiTrajectory, ReadsKitti00GroundTruthPairedByIndex) {
  const Trajectory trajectory = ReadKittiTrajectory(
      testing::SharedPath("data/evo_test_data/KITTI_00_gt.txt"));
  ASSERT_EQ(trajectory.size(), 4541u);
  EXPECT_EQ(trajectory.timestamps_s[0], 0.0);
  EXPECT_EQ(trajectory.timestamps_s[4540], 4540.0);
  // Second line of the file: translation column is (-4.690294e-02,
  // -2.839928e-02, 8.586941e-01).
  EXPECT_EQ(trajectory.world_from_cam[1].translation(),
            Eigen::Vector3d(-4.690294e-02, -2.839928e-02, 8.586941e-01));
  EXPECT_EQ(trajectory.world_from_cam[1](1, 0), -5.296506e-04);
}

TEST(KittiTrajectory, RejectsWrongColumnCountAndNonRotations) {
  const fs::path short_line = WriteText("kitti.txt", "1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadKittiTrajectory(short_line); }),
              HasSubstr(short_line.string() + ":1: expected 12 columns"));
  const fs::path scaled = WriteText("scaled.txt", "2 0 0 0 0 2 0 0 0 0 2 0\n");
  EXPECT_THAT(
      InputErrorOf([&] { ReadKittiTrajectory(scaled); }),
      HasSubstr(scaled.string() + ":1: the 3x3 block is not a rotation"));
}

TEST(SevenScenesPoses, ReadsTheRedkitchenFolderByFrameNumber) {
  const Trajectory trajectory =
      ReadSevenScenesPoses(testing::SharedPath("data/sevenscenes_redkitchen"));
  ASSERT_EQ(trajectory.size(), 400u);
  for (size_t i = 0; i < trajectory.size(); ++i) {
    ASSERT_EQ(trajectory.timestamps_s[i], static_cast<double>(i));
  }
  // frame-000005.pose.txt, first row and last column as stored in the file.
  const Rigid3d& pose = trajectory.world_from_cam[5];
  EXPECT_EQ(pose(0, 0), 9.090687600000000312e-01);
  EXPECT_EQ(pose.translation(),
            Eigen::Vector3d(-3.415570900000000076e-01,
                            1.341229000000000032e-02,
                            2.985036699999999987e-01));
}

TEST(SevenScenesPoses, ReadsASingleFileAndRejectsBadRows) {
  const Trajectory single = ReadSevenScenesPoses(
      testing::SharedPath("data/sevenscenes_redkitchen/frame-000005.pose.txt"));
  ASSERT_EQ(single.size(), 1u);
  EXPECT_EQ(single.timestamps_s[0], 5.0);
  const fs::path bad =
      WriteText("frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1\n0 0 0 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSevenScenesPoses(bad); }),
              HasSubstr(bad.string() + ":3: expected 4 columns"));
  const fs::path last_row = WriteText("frame-000002.pose.txt",
                                      "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSevenScenesPoses(last_row); }),
              HasSubstr(":4: the last row must be '0 0 0 1'"));
  EXPECT_THAT(InputErrorOf([&] {
                ReadSevenScenesPoses(testing::MakeTempDir("empty7"));
              }),
              HasSubstr("no frame-NNNNNN.pose.txt files"));
}

TEST(TrajectoryWriters, TumAndKittiRoundTripExactly) {
  Trajectory trajectory;
  for (int i = 0; i < 5; ++i) {
    trajectory.timestamps_s.push_back(1305031098.6659 + 0.1 * i);
    Rigid3d pose = Rigid3d::Identity();
    pose.linear() =
        Eigen::AngleAxisd(0.3 * i + 0.1, Eigen::Vector3d(1, 2, 3).normalized())
            .toRotationMatrix();
    pose.translation() = Eigen::Vector3d(0.1 * i, -1.0 / 3.0, 1e-7 * i);
    trajectory.world_from_cam.push_back(pose);
  }
  const fs::path dir = testing::MakeTempDir("writers");
  WriteTumTrajectory(dir / "t.txt", trajectory);
  WriteKittiTrajectory(dir / "k.txt", trajectory);
  const Trajectory tum = ReadTumTrajectory(dir / "t.txt");
  const Trajectory kitti = ReadKittiTrajectory(dir / "k.txt");
  ASSERT_EQ(tum.size(), 5u);
  ASSERT_EQ(kitti.size(), 5u);
  EXPECT_EQ(tum.timestamps_s, trajectory.timestamps_s);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(tum.world_from_cam[i].translation(),
              trajectory.world_from_cam[i].translation());
    EXPECT_TRUE(tum.world_from_cam[i].linear().isApprox(
        trajectory.world_from_cam[i].linear(), 1e-14));
    EXPECT_EQ(kitti.world_from_cam[i].matrix(),
              trajectory.world_from_cam[i].matrix());
  }
}

TEST(TrajectoryFormat, ParsesNamesAndRejectsOthers) {
  EXPECT_EQ(ParseTrajectoryFormat("tum"), TrajectoryFormat::kTum);
  EXPECT_EQ(ParseTrajectoryFormat("KITTI"), TrajectoryFormat::kKitti);
  EXPECT_EQ(ParseTrajectoryFormat("7scenes"), TrajectoryFormat::kSevenScenes);
  EXPECT_EQ(TrajectoryFormatName(TrajectoryFormat::kSevenScenes), "7scenes");
  EXPECT_THAT(InputErrorOf([] { ParseTrajectoryFormat("euroc"); }),
              HasSubstr("valid: tum, kitti, 7scenes"));
}

}  // namespace
}  // namespace vggt_slam
