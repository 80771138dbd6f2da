# Module sim: the submap simulator (docs/simulator.md).
vggt_slam_add_library(sim
  SOURCES
    noise.cc
    scene.cc
    sequence.cc
    simulator.cc
    simulate.cc
  PUBLIC_DEPS
    vggt_slam::backend
    vggt_slam::frontend
    vggt_slam::io
    vggt_slam::geometry
    vggt_slam::util
  PRIVATE_DEPS
    nlohmann_json::nlohmann_json
    opencv_imgcodecs
    opencv_imgproc)

vggt_slam_add_test(sim_noise_test SOURCES noise_test.cc DEPS vggt_slam::sim LABELS unit)
vggt_slam_add_test(sim_scene_test SOURCES scene_test.cc DEPS vggt_slam::sim LABELS unit)
vggt_slam_add_test(sim_sequence_test SOURCES sequence_test.cc DEPS vggt_slam::sim opencv_imgcodecs opencv_imgproc LABELS unit)
vggt_slam_add_test(sim_simulator_test SOURCES simulator_test.cc DEPS vggt_slam::sim LABELS unit)
vggt_slam_add_test(sim_simulate_test SOURCES simulate_test.cc DEPS vggt_slam::sim nlohmann_json::nlohmann_json LABELS unit)
