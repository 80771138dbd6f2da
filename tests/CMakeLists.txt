# Test support library and the CLI-level tests (e2e, interop).
add_library(vggt_slam_testing STATIC testing.cc)
add_library(vggt_slam::testing ALIAS vggt_slam_testing)
target_include_directories(vggt_slam_testing PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_compile_options(vggt_slam_testing PRIVATE ${VGGT_SLAM_WARNINGS})
target_compile_definitions(vggt_slam_testing PRIVATE
  VGGT_SLAM_DEFAULT_SHARED_DIR="${VGGT_SLAM_SHARED_DIR}"
  VGGT_SLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VGGT_SLAM_DEFAULT_BINARY_DIR="${PROJECT_BINARY_DIR}")

if(VGGT_SLAM_NN_ONLY)
  return()
endif()
# COLMAP and Open3D open the exports (issue 5).
vggt_slam_add_test(export_interop_test SOURCES export_interop_test.cc
  DEPS vggt_slam::io opencv_core opencv_imgproc opencv_imgcodecs
  LABELS interop TIMEOUT 1500)
