vggt_slam_add_library(util
  SOURCES error.cc file.cc logging.cc progress.cc string.cc image.cc statistics.cc process.cc
  PUBLIC_DEPS Threads::Threads)

vggt_slam_add_test(util_string_test SOURCES string_test.cc DEPS vggt_slam::util LABELS unit)
vggt_slam_add_test(util_file_test SOURCES file_test.cc DEPS vggt_slam::util LABELS unit)
vggt_slam_add_test(util_image_test SOURCES image_test.cc DEPS vggt_slam::util LABELS unit)
vggt_slam_add_test(util_statistics_test SOURCES statistics_test.cc DEPS vggt_slam::util LABELS unit)
vggt_slam_add_test(util_options_test SOURCES options_test.cc DEPS vggt_slam::util LABELS unit)
vggt_slam_add_test(util_process_test SOURCES process_test.cc DEPS vggt_slam::util LABELS unit)
