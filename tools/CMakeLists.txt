# The vggt-slam executable: one *_command.cc per subcommand, each only parsing
# flags and calling a library.
file(GLOB VGGT_SLAM_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(vggt-slam vggt_slam.cc cli.cc ${VGGT_SLAM_COMMAND_SOURCES})
target_compile_options(vggt-slam PRIVATE ${VGGT_SLAM_WARNINGS})
target_compile_definitions(vggt-slam PRIVATE VGGT_SLAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(vggt-slam PRIVATE CLI11::CLI11 vggt_slam::util vggt_slam::eval vggt_slam::sim)

# End-to-end tests of the subcommands (they run the built binary).
vggt_slam_add_test(evaluate_command_test SOURCES evaluate_command_test.cc
  DEPS GTest::gmock nlohmann_json::nlohmann_json LABELS e2e)
if(TARGET evaluate_command_test)
  add_dependencies(evaluate_command_test vggt-slam)
endif()
vggt_slam_add_test(simulate_command_test SOURCES simulate_command_test.cc
  DEPS vggt_slam::io nlohmann_json::nlohmann_json LABELS e2e)
if(TARGET simulate_command_test)
  add_dependencies(simulate_command_test vggt-slam)
endif()
