# Module eval: trajectory association, alignment, ATE/RPE and plots.
vggt_slam_add_library(eval
  SOURCES
    association.cc
    evaluate.cc
    metrics.cc
    plot.cc
  PUBLIC_DEPS
    vggt_slam::io
    vggt_slam::geometry
  PRIVATE_DEPS
    nlohmann_json::nlohmann_json
    opencv_core
    opencv_imgproc
    PNG::PNG)

# evo's saved results are zip archives; the test reads their stats.json.
find_package(PkgConfig REQUIRED)
pkg_check_modules(EVAL_LIBZIP REQUIRED IMPORTED_TARGET libzip)

vggt_slam_add_test(eval_association_test SOURCES association_test.cc DEPS vggt_slam::eval LABELS unit)
vggt_slam_add_test(eval_metrics_test SOURCES metrics_test.cc DEPS vggt_slam::eval LABELS unit)
vggt_slam_add_test(eval_evaluate_test SOURCES evaluate_test.cc
  DEPS vggt_slam::eval GTest::gmock nlohmann_json::nlohmann_json PkgConfig::EVAL_LIBZIP LABELS unit)
vggt_slam_add_test(eval_plot_test SOURCES plot_test.cc DEPS vggt_slam::eval opencv_imgcodecs LABELS unit)
