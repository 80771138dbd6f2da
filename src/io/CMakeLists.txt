# Module io: see docs/architecture.md.
# Debian's libzip CMake config insists on the zipcmp/zipmerge tools of another
# package; pkg-config needs only libzip-dev.
# An nn-only build (VGGT_SLAM_NN_ONLY, e.g. on a bare GPU machine) may lack
# libzip; it then reads safetensors only, and .pt/.ckpt files are refused
# with a message (torch_checkpoint_no_zip.cc).
if(VGGT_SLAM_NN_ONLY)
  find_package(PkgConfig)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(LIBZIP IMPORTED_TARGET libzip)
  endif()
else()
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
endif()

# The tensor-file readers form their own library so that nn can load weights
# without depending on the rest of io.
if(LIBZIP_FOUND)
  vggt_slam_add_library(tensorio
    SOURCES tensor_source.cc safetensors.cc torch_checkpoint.cc torch_checkpoint_zip.cc
    PUBLIC_DEPS vggt_slam::util
    PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::LIBZIP)
else()
  message(STATUS "vggt-slam: no libzip; tensorio reads safetensors only")
  vggt_slam_add_library(tensorio
    SOURCES tensor_source.cc safetensors.cc torch_checkpoint.cc torch_checkpoint_no_zip.cc
    PUBLIC_DEPS vggt_slam::util
    PRIVATE_DEPS nlohmann_json::nlohmann_json)
endif()

vggt_slam_add_test(io_safetensors_test SOURCES safetensors_test.cc
  DEPS vggt_slam::tensorio nlohmann_json::nlohmann_json LABELS unit)
if(LIBZIP_FOUND)
  vggt_slam_add_test(io_torch_checkpoint_test SOURCES torch_checkpoint_test.cc
    DEPS vggt_slam::tensorio PkgConfig::LIBZIP LABELS unit)
endif()
if(VGGT_SLAM_NN_ONLY)
  return()
endif()

vggt_slam_add_library(io
  SOURCES
    trajectory.cc
    colmap_model.cc
    dense_map.cc
    export.cc
    network_grid.cc
    ply.cc
    image.cc
    video.cc
  PUBLIC_DEPS
    vggt_slam::geometry
    vggt_slam::tensorio
    vggt_slam::util
  PRIVATE_DEPS
    opencv_core
    opencv_imgcodecs
    opencv_imgproc
    opencv_videoio
    JPEG::JPEG
    OpenImageIO::OpenImageIO)

vggt_slam_add_test(io_trajectory_test SOURCES trajectory_test.cc DEPS vggt_slam::io GTest::gmock LABELS unit)

vggt_slam_add_fuzzer(io_safetensors_fuzz SOURCES safetensors_fuzz.cc DEPS vggt_slam::tensorio)
vggt_slam_add_fuzzer(io_torch_checkpoint_fuzz SOURCES torch_checkpoint_fuzz.cc DEPS vggt_slam::tensorio)

vggt_slam_add_test(io_colmap_model_test SOURCES colmap_model_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_dense_map_test SOURCES dense_map_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_export_test SOURCES export_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_network_grid_test SOURCES network_grid_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_ply_test SOURCES ply_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_image_test SOURCES image_test.cc DEPS vggt_slam::io LABELS unit)
vggt_slam_add_test(io_video_test SOURCES video_test.cc DEPS vggt_slam::io LABELS unit)
