# Module nn: VGGT and SALAD (sharing one DINOv2 ViT) in libtorch.
# libtorch stays private: the public headers in include/vggt_slam/nn use plain
# C++ types only. Only layers.cc, vit.cc, vggt_model.cc, weights.cc,
# torch_device.cc, vggt.cc, salad_model.cc and salad.cc include ATen (each
# costs a slow compile; keep that list short).
vggt_slam_add_library(nn
  SOURCES
    config_json.cc
    vggt_config.cc
    salad_config.cc
    salad_input.cc
    precision.cc
    preprocess.cc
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
  PUBLIC_DEPS vggt_slam::util vggt_slam::tensorio
  PRIVATE_DEPS torch nlohmann_json::nlohmann_json)
if(TORCH_CUDA_LIBRARIES)
  target_compile_definitions(vggt_slam_nn PRIVATE VGGT_SLAM_WITH_CUDA=1)
endif()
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
vggt_slam_add_test(nn_weights_test SOURCES weights_test.cc DEPS vggt_slam::nn torch LABELS unit)
vggt_slam_add_test(nn_torch_compat_test SOURCES torch_compat_test.cc DEPS vggt_slam::nn torch LABELS unit)
vggt_slam_add_test(nn_torch_device_test SOURCES torch_device_test.cc DEPS vggt_slam::nn torch LABELS unit)
vggt_slam_add_test(nn_vit_test SOURCES vit_test.cc DEPS vggt_slam::nn torch LABELS parity)
vggt_slam_add_test(nn_vggt_model_test SOURCES vggt_model_test.cc
  DEPS vggt_slam::nn torch LABELS parity)
vggt_slam_add_test(nn_vggt_test SOURCES vggt_test.cc
  DEPS vggt_slam::nn torch nlohmann_json::nlohmann_json LABELS parity)
vggt_slam_add_test(nn_salad_config_test SOURCES salad_config_test.cc
  DEPS vggt_slam::nn LABELS unit)
vggt_slam_add_test(nn_salad_model_test SOURCES salad_model_test.cc
  DEPS vggt_slam::nn torch LABELS parity)
# Decodes the fixture PNGs with io.
if(NOT VGGT_SLAM_NN_ONLY)
  vggt_slam_add_test(nn_salad_test SOURCES salad_test.cc
    DEPS vggt_slam::nn vggt_slam::io LABELS parity)
endif()
