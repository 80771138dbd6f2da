vggt_slam_add_library(geometry
  SOURCES rigid.cc projective.cc
  PUBLIC_DEPS vggt_slam::util Eigen3::Eigen)

vggt_slam_add_test(geometry_rigid_test SOURCES rigid_test.cc DEPS vggt_slam::geometry LABELS unit)
vggt_slam_add_test(geometry_projective_test SOURCES projective_test.cc DEPS vggt_slam::geometry LABELS unit)
