# Module frontend: see docs/architecture.md. Torch-free: the SALAD and VGGT
# adapters that drive nn through the interfaces of submap_predictor.h live in
# pipeline.
#
# frontend_types: the submap prediction types and their confidence threshold
# (submap.h), all the back end and the simulator need, without OpenCV or FLANN.
vggt_slam_add_library(frontend_types
  SOURCES submap.cc
  PUBLIC_DEPS vggt_slam::geometry vggt_slam::util Eigen3::Eigen)

vggt_slam_add_library(frontend
  SOURCES keyframes.cc lucas_kanade.cc retrieval.cc
  PUBLIC_DEPS vggt_slam::frontend_types vggt_slam::geometry vggt_slam::util Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_video flann::flann_cpp)

vggt_slam_add_test(frontend_submap_test SOURCES submap_test.cc DEPS vggt_slam::frontend_types LABELS unit)
vggt_slam_add_test(frontend_keyframes_test SOURCES keyframes_test.cc DEPS vggt_slam::frontend vggt_slam::io opencv_imgproc LABELS unit)
vggt_slam_add_test(frontend_retrieval_test SOURCES retrieval_test.cc DEPS vggt_slam::frontend LABELS unit)
vggt_slam_add_test(frontend_lucas_kanade_test SOURCES lucas_kanade_test.cc DEPS vggt_slam::frontend vggt_slam::io opencv_imgproc opencv_video LABELS unit)
