# A control loop that feeds convmotion one frame a tick, built against an installed package:
#   cmake -S examples/streaming -B build-streaming -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-streaming
cmake_minimum_required(VERSION 3.16)
project(convmotion_streaming LANGUAGES CXX)

find_package(convmotion 0.1 CONFIG REQUIRED)

add_executable(stream_loop stream_loop.cpp)
target_compile_features(stream_loop PRIVATE cxx_std_17)
target_link_libraries(stream_loop PRIVATE convmotion::convmotion)
