# Module frontend: see docs/architecture.md.
vggt_slam_add_library(frontend
  SOURCES submap.cc keyframes.cc retrieval.cc image_retrieval.cc salad_descriptor_extractor.cc
  PUBLIC_DEPS vggt_slam::geometry vggt_slam::nn Eigen3::Eigen opencv_core
  PRIVATE_DEPS vggt_slam::io opencv_imgproc opencv_video flann::flann_cpp nlohmann_json::nlohmann_json)

vggt_slam_add_test(frontend_submap_test SOURCES submap_test.cc DEPS vggt_slam::frontend LABELS unit)
vggt_slam_add_test(frontend_keyframes_test SOURCES keyframes_test.cc DEPS vggt_slam::frontend opencv_imgcodecs opencv_imgproc LABELS unit)
vggt_slam_add_test(frontend_retrieval_test SOURCES retrieval_test.cc DEPS vggt_slam::frontend LABELS unit)
vggt_slam_add_test(frontend_image_retrieval_test SOURCES image_retrieval_test.cc DEPS vggt_slam::frontend nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(frontend_salad_descriptor_extractor_test SOURCES salad_descriptor_extractor_test.cc DEPS vggt_slam::frontend vggt_slam::io LABELS parity)
