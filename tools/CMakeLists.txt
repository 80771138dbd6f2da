# Two executables built from one command table (tools/vggt_slam.cc):
#   vggt-slam       commands whose libraries load in milliseconds (evaluate);
#                   it execs vggt-slam-full for every other command.
#   vggt-slam-full  every command; it links libtorch, OpenImageIO and Ceres,
#                   whose loading alone takes ~1 s.
# Each *_command.cc only parses flags and calls a library.
add_library(vggt_slam_cli STATIC cli.cc)
target_compile_options(vggt_slam_cli PRIVATE ${VGGT_SLAM_WARNINGS})
target_link_libraries(vggt_slam_cli PUBLIC CLI11::CLI11 vggt_slam::util)

add_executable(vggt-slam vggt_slam.cc light_commands.cc evaluate_command.cc)
target_compile_options(vggt-slam PRIVATE ${VGGT_SLAM_WARNINGS})
target_compile_definitions(vggt-slam PRIVATE VGGT_SLAM_VERSION="${PROJECT_VERSION}")
# --as-needed keeps libraries that the linked objects never call (OpenImageIO
# and libzip, reached through io's other files) out of the start-up.
target_link_options(vggt-slam PRIVATE LINKER:--as-needed)
target_link_libraries(vggt-slam PRIVATE vggt_slam_cli vggt_slam::eval vggt_slam::io)

file(GLOB VGGT_SLAM_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(vggt-slam-full vggt_slam.cc full_commands.cc ${VGGT_SLAM_COMMAND_SOURCES})
target_compile_options(vggt-slam-full PRIVATE ${VGGT_SLAM_WARNINGS})
target_compile_definitions(vggt-slam-full PRIVATE VGGT_SLAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(vggt-slam-full PRIVATE vggt_slam_cli vggt_slam::eval vggt_slam::io
  vggt_slam::nn vggt_slam::frontend vggt_slam::sim vggt_slam::pipeline)
# The light executable is useless without the full one beside it.
add_dependencies(vggt-slam vggt-slam-full)

# Installed, they keep the run paths of the shared libraries they link from
# outside the build (libtorch in a torch wheel's folder, not a system path).
set_target_properties(vggt-slam vggt-slam-full PROPERTIES INSTALL_RPATH_USE_LINK_PATH ON)
install(TARGETS vggt-slam vggt-slam-full RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# End-to-end tests of the subcommands (they run the built binary).
vggt_slam_add_test(vggt_slam_test SOURCES vggt_slam_test.cc DEPS GTest::gmock LABELS e2e)
vggt_slam_add_test(evaluate_command_test SOURCES evaluate_command_test.cc
  DEPS GTest::gmock nlohmann_json::nlohmann_json LABELS e2e)
vggt_slam_add_test(vggt_commands_test SOURCES vggt_commands_test.cc
  DEPS vggt_slam::nn vggt_slam::io LABELS e2e)
vggt_slam_add_test(simulate_command_test SOURCES simulate_command_test.cc
  DEPS vggt_slam::io nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 1200)
vggt_slam_add_test(reconstruct_command_test SOURCES reconstruct_command_test.cc
  DEPS vggt_slam::io vggt_slam::nn vggt_slam::sim nlohmann_json::nlohmann_json opencv_imgcodecs
  opencv_imgproc LABELS e2e TIMEOUT 1800)
vggt_slam_add_test(batch_command_test SOURCES batch_command_test.cc
  LABELS e2e TIMEOUT 1800)
vggt_slam_add_test(query_command_test SOURCES query_command_test.cc
  DEPS vggt_slam::io vggt_slam::nn nlohmann_json::nlohmann_json Eigen3::Eigen LABELS e2e TIMEOUT 600)
vggt_slam_add_test(retrieve_command_test SOURCES retrieve_command_test.cc
  DEPS vggt_slam::tensorio nlohmann_json::nlohmann_json LABELS e2e)
foreach(test vggt_slam_test evaluate_command_test vggt_commands_test simulate_command_test
        reconstruct_command_test retrieve_command_test query_command_test
        batch_command_test)
  if(TARGET ${test})
    add_dependencies(${test} vggt-slam)
  endif()
endforeach()
