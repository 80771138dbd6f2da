# Module sim: the submap simulator (docs/simulator.md). It sits beside backend
# and uses nothing above frontend; the driver that feeds it to the back end
# (`vggt-slam simulate`) is pipeline/simulate.cc.
vggt_slam_add_library(sim
  SOURCES
    noise.cc
    scene.cc
    sequence.cc
    simulator.cc
  PUBLIC_DEPS
    vggt_slam::frontend
    vggt_slam::io
    vggt_slam::geometry
    vggt_slam::util
  PRIVATE_DEPS
    opencv_imgcodecs
    opencv_imgproc)

vggt_slam_add_test(sim_noise_test SOURCES noise_test.cc DEPS vggt_slam::sim LABELS unit)
vggt_slam_add_test(sim_scene_test SOURCES scene_test.cc DEPS vggt_slam::sim LABELS unit)
vggt_slam_add_test(sim_sequence_test SOURCES sequence_test.cc DEPS vggt_slam::sim opencv_imgcodecs opencv_imgproc LABELS unit)
vggt_slam_add_test(sim_simulator_test SOURCES simulator_test.cc DEPS vggt_slam::sim LABELS unit)
