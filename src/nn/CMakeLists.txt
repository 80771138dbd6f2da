# Module nn: VGGT and SALAD (sharing one DINOv2 ViT) and PE-Core CLIP in
# libtorch.
# libtorch stays private: the public headers in include/vggt_slam/nn use plain
# C++ types only. Only the sources listed at target_precompile_headers below
# include ATen (each costs a slow compile; keep that list short).
# PE-Core (and SAM 3, whose text encoder reuses its blocks) and the CLIP
# tokenizer need ICU (Unicode properties, case mapping,
# normalisation) and zlib (the gzipped BPE vocabulary). An nn-only build on a
# bare machine may lack them; it then leaves PE-Core out.
set(nn_pe_core_sources)
set(nn_pe_core_deps)
if(VGGT_SLAM_NN_ONLY)
  find_package(ICU COMPONENTS uc)
  find_package(ZLIB)
else()
  find_package(ICU REQUIRED COMPONENTS uc)
  find_package(ZLIB REQUIRED)
endif()
# Internal cache entry: benchmarks/ reads it too.
if(ICU_FOUND AND ZLIB_FOUND)
  set(VGGT_SLAM_WITH_PE_CORE ON CACHE INTERNAL "nn has PE-Core")
  set(nn_pe_core_sources html_unescape.cc clip_tokenizer.cc pe_core_config.cc
      pe_core_model.cc pe_core.cc sam3_model.cc sam3.cc)
  set(nn_pe_core_deps ICU::uc ZLIB::ZLIB)
else()
  set(VGGT_SLAM_WITH_PE_CORE OFF CACHE INTERNAL "nn has PE-Core")
  message(STATUS "vggt-slam: no ICU or zlib; nn is built without PE-Core")
endif()

vggt_slam_add_library(nn
  SOURCES
    config_json.cc
    vggt_config.cc
    salad_config.cc
    sam3_config.cc
    salad_input.cc
    precision.cc
    preprocess.cc
    renamed_tensors.cc
    match_score.cc
    vggt_files.cc
    layers.cc
    vit.cc
    vggt_model.cc
    weights.cc
    torch_device.cc
    vggt.cc
    salad_model.cc
    salad.cc
    ${nn_pe_core_sources}
  PUBLIC_DEPS vggt_slam::util vggt_slam::tensorio
  PRIVATE_DEPS torch nlohmann_json::nlohmann_json ${nn_pe_core_deps})
if(VGGT_SLAM_WITH_PE_CORE)
  # The vocabulary shipped in models/clip, installed (with its licence) into
  # <prefix>/share/vggt-slam/clip. DefaultClipVocabPath() looks for it there
  # from the running executable (<prefix>/bin, whatever --prefix was given),
  # then in the source tree (build-tree programs and tests).
  set(clip_install_dir ${CMAKE_INSTALL_DATADIR}/vggt-slam/clip)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/clip/ DESTINATION ${clip_install_dir})
  file(RELATIVE_PATH clip_from_bin ${CMAKE_INSTALL_FULL_BINDIR}
       ${CMAKE_INSTALL_FULL_DATADIR}/vggt-slam/clip)
  set(clip_vocab bpe_simple_vocab_16e6.txt.gz)
  set_source_files_properties(clip_tokenizer.cc PROPERTIES COMPILE_DEFINITIONS
    "VGGT_SLAM_CLIP_VOCAB_DEFAULT=\"${PROJECT_SOURCE_DIR}/models/clip/${clip_vocab}\";VGGT_SLAM_CLIP_VOCAB_FROM_BIN=\"${clip_from_bin}/${clip_vocab}\"")
endif()
if(TORCH_CUDA_LIBRARIES)
  # On torch_device.cc only: a target-wide definition would also enter the
  # precompiled header below.
  set_property(SOURCE torch_device.cc APPEND PROPERTY COMPILE_DEFINITIONS
               VGGT_SLAM_WITH_CUDA=1)
endif()
# ATen's headers cost about 15 s in every translation unit that includes them,
# and CI builds nn twice (libtorch 2.11 and 1.13): they are parsed once for
# the library and once for the tests that use the internal headers
# (nn_torch_test_pch below).
# The other sources skip it (loading it costs about 2 s).
target_precompile_headers(vggt_slam_nn PRIVATE torch_compat.h)
get_target_property(nn_sources vggt_slam_nn SOURCES)
list(REMOVE_ITEM nn_sources layers.cc vit.cc vggt_model.cc weights.cc torch_device.cc
     vggt.cc salad_model.cc salad.cc pe_core_model.cc pe_core.cc sam3_model.cc sam3.cc)
set_source_files_properties(${nn_sources} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
# The torch wheels' libtorch.so and libtorch_cpu.so export copies of
# libstdc++ functions they link statically (std::filesystem among them;
# pytorch/pytorch#133437). Listed before libstdc++.so in an executable's
# NEEDED entries they win symbol lookup, and their std::filesystem::remove_all
# jumps to address 0. Every executable that links nn therefore names
# libstdc++ first.
target_link_options(vggt_slam_nn INTERFACE
  "SHELL:-Wl,--push-state,--no-as-needed -lstdc++ -Wl,--pop-state")

vggt_slam_add_test(nn_vggt_config_test SOURCES vggt_config_test.cc
  DEPS vggt_slam::nn nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(nn_precision_test SOURCES precision_test.cc DEPS vggt_slam::nn LABELS unit)
vggt_slam_add_test(nn_match_score_test SOURCES match_score_test.cc
  DEPS vggt_slam::nn nlohmann_json::nlohmann_json LABELS unit parity)
vggt_slam_add_test(nn_vggt_files_test SOURCES vggt_files_test.cc DEPS vggt_slam::nn LABELS unit)
# The preprocessing parity test decodes the fixture PNGs with io.
if(NOT VGGT_SLAM_NN_ONLY)
  vggt_slam_add_test(nn_preprocess_test SOURCES preprocess_test.cc
    DEPS vggt_slam::nn vggt_slam::io LABELS parity)
endif()
# The tests of the internal (ATen) headers share one precompiled header, made
# with their flags (libraries are position-independent, executables not).
# A target with a PCH needs a source: an empty one.
if(VGGT_SLAM_BUILD_TESTS)
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/nn_torch_test_pch.cc CONTENT "")
  add_library(nn_torch_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/nn_torch_test_pch.cc)
  target_compile_options(nn_torch_test_pch PRIVATE ${VGGT_SLAM_WARNINGS})
  target_link_libraries(nn_torch_test_pch PRIVATE vggt_slam::nn torch GTest::gtest)
  target_precompile_headers(nn_torch_test_pch PRIVATE torch_compat.h <gtest/gtest.h>)
endif()
function(nn_torch_test name)
  vggt_slam_add_test(${name} ${ARGN} PCH nn_torch_test_pch)
endfunction()
nn_torch_test(nn_weights_test SOURCES weights_test.cc DEPS vggt_slam::nn torch LABELS unit)
nn_torch_test(nn_layers_test SOURCES layers_test.cc DEPS vggt_slam::nn torch LABELS unit)
vggt_slam_add_test(nn_renamed_tensors_test SOURCES renamed_tensors_test.cc
  DEPS vggt_slam::nn vggt_slam::tensorio LABELS unit)
nn_torch_test(nn_torch_compat_test SOURCES torch_compat_test.cc DEPS vggt_slam::nn torch LABELS unit)
nn_torch_test(nn_torch_device_test SOURCES torch_device_test.cc DEPS vggt_slam::nn torch LABELS unit)
nn_torch_test(nn_vit_test SOURCES vit_test.cc DEPS vggt_slam::nn torch LABELS parity)
nn_torch_test(nn_vggt_model_test SOURCES vggt_model_test.cc
  DEPS vggt_slam::nn torch LABELS parity)
vggt_slam_add_test(nn_vggt_test SOURCES vggt_test.cc
  DEPS vggt_slam::nn torch nlohmann_json::nlohmann_json LABELS parity)
vggt_slam_add_test(nn_salad_config_test SOURCES salad_config_test.cc
  DEPS vggt_slam::nn LABELS unit)
vggt_slam_add_test(nn_sam3_config_test SOURCES sam3_config_test.cc
  DEPS vggt_slam::nn LABELS unit)
nn_torch_test(nn_salad_model_test SOURCES salad_model_test.cc
  DEPS vggt_slam::nn torch LABELS parity)
# Decodes the fixture PNGs with io.
if(NOT VGGT_SLAM_NN_ONLY)
  vggt_slam_add_test(nn_salad_test SOURCES salad_test.cc
    DEPS vggt_slam::nn vggt_slam::io LABELS parity)
endif()

if(VGGT_SLAM_WITH_PE_CORE)
  vggt_slam_add_test(nn_html_unescape_test SOURCES html_unescape_test.cc
    DEPS vggt_slam::nn LABELS unit)
  vggt_slam_add_test(nn_clip_tokenizer_test SOURCES clip_tokenizer_test.cc
    DEPS vggt_slam::nn vggt_slam::tensorio LABELS unit parity)
  vggt_slam_add_test(nn_pe_core_config_test SOURCES pe_core_config_test.cc
    DEPS vggt_slam::nn nlohmann_json::nlohmann_json LABELS unit)
  nn_torch_test(nn_pe_core_model_test SOURCES pe_core_model_test.cc
    DEPS vggt_slam::nn torch nlohmann_json::nlohmann_json LABELS parity)
  vggt_slam_add_test(nn_pe_core_test SOURCES pe_core_test.cc
    DEPS vggt_slam::nn vggt_slam::tensorio LABELS parity)
  # SAM 3's text encoder is built from PE-Core's text blocks.
  nn_torch_test(nn_sam3_model_test SOURCES sam3_model_test.cc
    DEPS vggt_slam::nn torch nlohmann_json::nlohmann_json LABELS parity)
  vggt_slam_add_test(nn_sam3_test SOURCES sam3_test.cc
    DEPS vggt_slam::nn vggt_slam::tensorio torch nlohmann_json::nlohmann_json
    LABELS parity)
endif()
