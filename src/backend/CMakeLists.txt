# Module backend: the SL(4) factor graph on Ceres, inter-edge alignments and
# the global reconstruction (METHOD.md §4-§6, §8). Ceres stays out of the
# public headers (sl4_factor.h is private to this folder).
vggt_slam_add_library(backend
  SOURCES sl4.cc sl4_factor.cc block_cholesky.cc alignment.cc submap_graph.cc reconstruction.cc
  PUBLIC_DEPS vggt_slam::frontend_types vggt_slam::geometry vggt_slam::util Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)

set(backend_test_deps vggt_slam::backend Ceres::ceres)
vggt_slam_add_test(backend_sl4_test SOURCES sl4_test.cc DEPS ${backend_test_deps} LABELS unit)
vggt_slam_add_test(backend_sl4_factor_test SOURCES sl4_factor_test.cc DEPS ${backend_test_deps} GTest::gmock LABELS unit)
vggt_slam_add_test(backend_block_cholesky_test SOURCES block_cholesky_test.cc DEPS ${backend_test_deps} LABELS unit)
vggt_slam_add_test(backend_alignment_test SOURCES alignment_test.cc DEPS ${backend_test_deps} LABELS unit)
vggt_slam_add_test(backend_submap_graph_test SOURCES submap_graph_test.cc DEPS ${backend_test_deps} LABELS unit)
vggt_slam_add_test(backend_reconstruction_test SOURCES reconstruction_test.cc DEPS ${backend_test_deps} LABELS unit)
