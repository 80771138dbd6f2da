# A program outside this project that uses the installed vggt-slam package
# (tests/install_consumer_test.cc configures it with CMAKE_PREFIX_PATH set to
# a temporary install prefix). It links a torch-free library only.
cmake_minimum_required(VERSION 3.25)
project(vggt_slam_install_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(vggt_slam 0.1 REQUIRED COMPONENTS eval)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE vggt_slam::eval)
