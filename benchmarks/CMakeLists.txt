# Benchmarks: built with the project, run by hand (never from ctest).
# See benchmarks/README.md for how to run them and report results.

# Not a Google Benchmark: one long run per case, each in a child process.
# Built in nn-only builds too (scripts/gpu_check.sh).
add_executable(vggt_benchmark vggt_benchmark.cc)
target_compile_options(vggt_benchmark PRIVATE ${VGGT_SLAM_WARNINGS})
target_link_libraries(vggt_benchmark PRIVATE vggt_slam::nn torch)
target_include_directories(vggt_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/nn)
if(VGGT_SLAM_WITH_PE_CORE)
  add_executable(pe_core_benchmark pe_core_benchmark.cc)
  target_compile_options(pe_core_benchmark PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(pe_core_benchmark PRIVATE vggt_slam::nn torch)
  target_include_directories(pe_core_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/nn)
  add_executable(sam3_benchmark sam3_benchmark.cc)
  target_compile_options(sam3_benchmark PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(sam3_benchmark PRIVATE vggt_slam::nn torch)
  target_include_directories(sam3_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/nn)
endif()
if(VGGT_SLAM_NN_ONLY)
  return()
endif()

find_package(benchmark REQUIRED)

if(VGGT_SLAM_WITH_PE_CORE)
  # Outside nn-only builds it also times the ranking of `vggt-slam query`.
  target_link_libraries(pe_core_benchmark PRIVATE vggt_slam::pipeline)
  target_compile_definitions(pe_core_benchmark PRIVATE VGGT_SLAM_BENCHMARK_QUERY=1)
endif()

# vggt_slam_add_benchmark(<name> SOURCES ... DEPS ...)
function(vggt_slam_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
endfunction()

# One line per benchmark below.
vggt_slam_add_benchmark(export_benchmark SOURCES export_benchmark.cc DEPS vggt_slam::io)
vggt_slam_add_benchmark(retrieval_benchmark SOURCES retrieval_benchmark.cc DEPS vggt_slam::frontend)
vggt_slam_add_benchmark(evaluate_benchmark SOURCES evaluate_benchmark.cc DEPS vggt_slam::eval)
vggt_slam_add_benchmark(loop_verification_benchmark SOURCES loop_verification_benchmark.cc
  DEPS vggt_slam::pipeline)
vggt_slam_add_benchmark(salad_benchmark SOURCES salad_benchmark.cc DEPS vggt_slam::nn torch)
target_include_directories(salad_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/src/nn)
# Not a Google Benchmark either: one growing graph per configuration.
vggt_slam_add_benchmark(backend_benchmark SOURCES backend_benchmark.cc DEPS vggt_slam::backend)
# Not a Google Benchmark: passes over real frames (keyframe_benchmark.sh).
vggt_slam_add_benchmark(keyframe_benchmark SOURCES keyframe_benchmark.cc
  DEPS vggt_slam::frontend vggt_slam::io)
