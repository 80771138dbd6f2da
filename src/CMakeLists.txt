# Modules, dependencies pointing down; the layers and the diagram are in
# docs/architecture.md.

# libFuzzer targets: every library below is instrumented for coverage; ASan and
# UBSan come from VGGT_SLAM_SANITIZE. Configure with
#   -DCMAKE_CXX_COMPILER=clang++ -DVGGT_SLAM_BUILD_FUZZERS=ON -DVGGT_SLAM_SANITIZE=ON
if(VGGT_SLAM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR NOT VGGT_SLAM_SANITIZE)
    message(FATAL_ERROR "VGGT_SLAM_BUILD_FUZZERS needs CMAKE_CXX_COMPILER=clang++ and VGGT_SLAM_SANITIZE=ON")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# vggt_slam_add_fuzzer(<name> SOURCES ... DEPS ...): a libFuzzer executable,
# defined only when VGGT_SLAM_BUILD_FUZZERS is on.
function(vggt_slam_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(NOT VGGT_SLAM_BUILD_FUZZERS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

add_subdirectory(util)
if(VGGT_SLAM_NN_ONLY)
  add_subdirectory(io)  # tensorio only
  add_subdirectory(nn)
  return()
endif()
add_subdirectory(geometry)
add_subdirectory(objects)
add_subdirectory(io)
add_subdirectory(nn)
add_subdirectory(frontend)
add_subdirectory(eval)
add_subdirectory(backend)
add_subdirectory(sim)
add_subdirectory(pipeline)
