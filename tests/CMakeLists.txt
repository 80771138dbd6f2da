# Test support library and the CLI-level tests (e2e, interop).
add_library(vggt_slam_testing STATIC testing.cc elf.cc)
add_library(vggt_slam::testing ALIAS vggt_slam_testing)
target_include_directories(vggt_slam_testing PUBLIC ${PROJECT_SOURCE_DIR}/include)
# GoogleTest: temp folders are removed after a passing test program.
target_link_libraries(vggt_slam_testing PRIVATE GTest::gtest)
target_compile_options(vggt_slam_testing PRIVATE ${VGGT_SLAM_WARNINGS})
target_compile_definitions(vggt_slam_testing PRIVATE
  VGGT_SLAM_DEFAULT_SHARED_DIR="${VGGT_SLAM_SHARED_DIR}"
  VGGT_SLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VGGT_SLAM_DEFAULT_BINARY_DIR="${PROJECT_BINARY_DIR}")

# Every test program parses GoogleTest's headers (about 2 s a translation
# unit): vggt_slam_add_test makes them reuse this one precompiled copy.
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cc CONTENT "")
add_library(vggt_slam_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cc)
target_compile_options(vggt_slam_test_pch PRIVATE ${VGGT_SLAM_WARNINGS})
target_link_libraries(vggt_slam_test_pch PRIVATE GTest::gtest)
target_precompile_headers(vggt_slam_test_pch PRIVATE
  <gtest/gtest.h> <filesystem> <fstream> <sstream> <string> <vector>)

if(VGGT_SLAM_NN_ONLY)
  return()
endif()
# COLMAP and Open3D open the exports (issue 5).
vggt_slam_add_test(export_interop_test SOURCES export_interop_test.cc
  DEPS vggt_slam::io opencv_core opencv_imgproc opencv_imgcodecs
  LABELS interop TIMEOUT 1500)

# The torch-free modules stay torch-free (readelf -d on their test executables
# and the back-end benchmark). Generator expressions: the targets are defined
# in src/ and benchmarks/, after this folder.
set(VGGT_SLAM_TORCH_FREE_TARGETS
  frontend_submap_test
  backend_sl4_test backend_sl4_factor_test backend_block_cholesky_test backend_alignment_test
  backend_submap_graph_test backend_reconstruction_test
  sim_noise_test sim_scene_test sim_sequence_test sim_simulator_test
  eval_association_test eval_metrics_test eval_evaluate_test eval_plot_test
  objects_box_test)
if(VGGT_SLAM_BUILD_BENCHMARKS)
  list(APPEND VGGT_SLAM_TORCH_FREE_TARGETS backend_benchmark)
endif()
set(torch_free_lines "")
foreach(target ${VGGT_SLAM_TORCH_FREE_TARGETS})
  string(APPEND torch_free_lines "$<TARGET_FILE:${target}>\n")
endforeach()
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/torch_free_binaries.txt
  CONTENT "${torch_free_lines}")
vggt_slam_add_test(layering_test SOURCES layering_test.cc LABELS unit)
target_compile_definitions(layering_test PRIVATE
  VGGT_SLAM_TORCH_FREE_BINARIES="${CMAKE_CURRENT_BINARY_DIR}/torch_free_binaries.txt")
add_dependencies(layering_test ${VGGT_SLAM_TORCH_FREE_TARGETS})

# The installed package works for a program outside the project (issue 15).
# It installs the whole build, so it needs every installed target built.
vggt_slam_add_test(install_consumer_test SOURCES install_consumer_test.cc
  DEPS GTest::gmock LABELS interop TIMEOUT 900)
target_compile_definitions(install_consumer_test PRIVATE
  VGGT_SLAM_CMAKE_COMMAND="${CMAKE_COMMAND}")
