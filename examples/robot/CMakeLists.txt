# A robot's control loop: timestamped joint positions in, predicted joint positions out,
# built against an installed package:
#   cmake -S examples/robot -B build-robot -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-robot
cmake_minimum_required(VERSION 3.16)
project(convmotion_robot LANGUAGES CXX)

find_package(convmotion 0.1 CONFIG REQUIRED)

add_executable(robot_loop robot_loop.cpp)
target_compile_features(robot_loop PRIVATE cxx_std_17)
target_link_libraries(robot_loop PRIVATE convmotion::convmotion)
