# Module frontend: see docs/architecture.md.
vggt_slam_add_library(frontend
  SOURCES submap.cc
  PUBLIC_DEPS vggt_slam::geometry Eigen3::Eigen)

vggt_slam_add_test(frontend_submap_test SOURCES submap_test.cc DEPS vggt_slam::frontend LABELS unit)
