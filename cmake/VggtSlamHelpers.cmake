# Helpers that give every library, test and tool of the project the same flags.

set(VGGT_SLAM_WARNINGS -Wall -Wextra -Werror)

# vggt_slam_add_library(<module> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target vggt_slam_<module> and alias vggt_slam::<module>, and installs
# it into the export set vggt_slamTargets (see the top-level CMakeLists.txt).
function(vggt_slam_add_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target vggt_slam_${module})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(vggt_slam::${module} ALIAS ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(${target} PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  # Installed as vggt_slam::<module> (cmake/vggt_slamConfig.cmake.in).
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON
                                             EXPORT_NAME ${module})
  install(TARGETS ${target} EXPORT vggt_slamTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()

# vggt_slam_add_test(<name> SOURCES ... DEPS ... LABELS ... [TIMEOUT s] [PCH target])
# One GoogleTest executable per source file; every test case becomes a CTest
# test with the given labels, run from the project root so that relative data
# paths such as ../shared work as documented. Its precompiled header is that
# of PCH (default vggt_slam_test_pch: GoogleTest; none for tests that link
# torch directly), which must be built with the same flags.
function(vggt_slam_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;PCH" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT VGGT_SLAM_BUILD_TESTS)
    return()
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} vggt_slam::testing GTest::gtest GTest::gtest_main)
  # Tests that link torch directly get its compile definitions (Debian's
  # libtorch 1.13 defines _GLIBCXX_USE_CXX11_ABI), which a PCH made without
  # them would refuse: they take none unless they name one made with torch.
  if(NOT ARG_PCH AND NOT "torch" IN_LIST ARG_DEPS)
    set(ARG_PCH vggt_slam_test_pch)  # tests/CMakeLists.txt
  endif()
  if(ARG_PCH)
    target_precompile_headers(${name} REUSE_FROM ${ARG_PCH})
    # A PCH that does not fit is only slower, never an error.
    target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-error=invalid-pch>)
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    # POST_BUILD: CMake 3.25's PRE_TEST mode can leave self-including
    # *_include.cmake files after an automatic re-configure.
    DISCOVERY_MODE POST_BUILD
    DISCOVERY_TIMEOUT 120
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
               ENVIRONMENT "VGGT_SLAM_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()
