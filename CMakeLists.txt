cmake_minimum_required(VERSION 3.25)
project(vggt_slam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VGGT_SLAM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(VGGT_SLAM_BUILD_BENCHMARKS "Build the benchmarks in benchmarks/" ON)
option(VGGT_SLAM_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VGGT_SLAM_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(VGGT_SLAM_USE_LLD "Link with lld where the compiler accepts -fuse-ld=lld" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(VggtSlamHelpers)

# lld links a test against libtorch, OpenCV and Ceres in ~0.2 s against GNU
# ld's ~2.2 s; with ~200 test and tool executables that is minutes of CI.
if(VGGT_SLAM_USE_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX "-fuse-ld=lld" VGGT_SLAM_HAVE_LLD)
  if(VGGT_SLAM_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()

if(VGGT_SLAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

option(VGGT_SLAM_NN_ONLY
  "Build only util, tensorio and nn with their tests and the VGGT benchmark; needs nothing but libtorch, nlohmann_json and GoogleTest (the libtorch 1.13 CI build, scripts/gpu_check.sh)"
  OFF)

find_package(Threads REQUIRED)
find_package(Torch REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
if(NOT VGGT_SLAM_NN_ONLY)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(Ceres REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video videoio)
  find_package(OpenImageIO REQUIRED)
  find_package(PNG REQUIRED)
  find_package(JPEG REQUIRED)
  find_package(flann REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(OpenSSL REQUIRED COMPONENTS Crypto)
  find_package(Qhull REQUIRED)
endif()
if(TORCH_CUDA_LIBRARIES)
  message(STATUS "vggt-slam: libtorch ${Torch_VERSION} with CUDA, from ${Torch_DIR}")
else()
  message(STATUS "vggt-slam: libtorch ${Torch_VERSION}, CPU only, from ${Torch_DIR}")
endif()
if(VGGT_SLAM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()

# Shared test data lives beside the checkout (../shared); tests may override it
# with the VGGT_SLAM_SHARED_DIR environment variable.
set(VGGT_SLAM_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder with the shared fixtures and data")

if(VGGT_SLAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
add_subdirectory(src)
if(NOT VGGT_SLAM_NN_ONLY)
  add_subdirectory(tools)
endif()
if(VGGT_SLAM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# `cmake --install`: the executables (tools/), the public headers, the static
# libraries and a CMake package, so that find_package(vggt_slam) gives
# vggt_slam::<module> (tests/install_consumer_test.cc builds against it).
install(DIRECTORY include/vggt_slam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN testing EXCLUDE)
include(CMakePackageConfigHelpers)
set(VGGT_SLAM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vggt_slam)
install(EXPORT vggt_slamTargets NAMESPACE vggt_slam:: DESTINATION ${VGGT_SLAM_CMAKE_DIR})
configure_package_config_file(cmake/vggt_slamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/vggt_slamConfig.cmake
  INSTALL_DESTINATION ${VGGT_SLAM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vggt_slamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vggt_slamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vggt_slamConfigVersion.cmake
        DESTINATION ${VGGT_SLAM_CMAKE_DIR})
