# Module io: see docs/architecture.md.

vggt_slam_add_library(io
  SOURCES
    trajectory.cc
  PUBLIC_DEPS
    vggt_slam::geometry
    vggt_slam::util)

vggt_slam_add_test(io_trajectory_test SOURCES trajectory_test.cc DEPS vggt_slam::io GTest::gmock LABELS unit)
