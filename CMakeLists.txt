cmake_minimum_required(VERSION 3.25)
project(convmotion VERSION 0.1.0 LANGUAGES C CXX)

option(CONVMOTION_WERROR "Treat compiler warnings as errors" OFF)
option(CONVMOTION_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CONVMOTION_BUILD_CLI "Build the motionpred command-line tool" ON)
option(CONVMOTION_BUILD_BENCH "Build the Google Benchmark microbenchmarks in bench/" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# The library's sources, compiled once and linked into both the static and the shared
# library. Append new library sources here.
set(CONVMOTION_SOURCES
  src/safetensors.cpp
  src/model.cpp
  src/forecaster.cpp
  src/streaming.cpp
  src/csv.cpp
  src/evaluation.cpp
  src/c_api.cpp
  src/kernels/im2col.cpp
  src/kernels/gemm.cpp
  src/kernels/activation.cpp
  src/kernels/conv_naive.cpp)

# Dependencies: Debian packages only (scripts/install-deps.sh), nothing downloaded.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(Eigen3 3.3 REQUIRED CONFIG)
find_package(Threads REQUIRED)

add_library(convmotion_warnings INTERFACE)
target_compile_options(convmotion_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>
                                                     $<$<COMPILE_LANGUAGE:CXX>:-Woverloaded-virtual>
                                                     $<$<BOOL:${CONVMOTION_WERROR}>:-Werror>)

# One set of objects, compiled with hidden visibility so that the shared library exports
# only what the public headers mark CONVMOTION_API (include/convmotion/export.h), linked twice:
#   convmotion         libconvmotion.a: motionpred, the tests and bench link it (they also use
#                      the internal headers in src/); installed as convmotion::convmotion_static
#   convmotion_shared  libconvmotion.so.<SOVERSION>; installed as convmotion::convmotion_shared
# Installed, convmotion::convmotion is the shared one (cmake/convmotionConfig.cmake.in).
add_library(convmotion_objects OBJECT ${CONVMOTION_SOURCES})
set_target_properties(convmotion_objects PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(convmotion_objects PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(convmotion_objects PRIVATE PkgConfig::OPENBLAS nlohmann_json::nlohmann_json Eigen3::Eigen
                                                 Threads::Threads convmotion_warnings)
target_compile_definitions(convmotion_objects PRIVATE CONVMOTION_VERSION="${PROJECT_VERSION}")

# Before 1.0 a minor release may change the ABI, so the soname carries the minor version.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(CONVMOTION_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(CONVMOTION_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
include(GNUInstallDirs)
add_library(convmotion STATIC $<TARGET_OBJECTS:convmotion_objects>)
add_library(convmotion_shared SHARED $<TARGET_OBJECTS:convmotion_objects>)
foreach(target convmotion convmotion_shared)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PRIVATE PkgConfig::OPENBLAS Threads::Threads)
endforeach()
target_compile_definitions(convmotion INTERFACE $<BUILD_INTERFACE:CONVMOTION_VERSION="${PROJECT_VERSION}">)
set_target_properties(convmotion PROPERTIES EXPORT_NAME convmotion_static)
set_target_properties(convmotion_shared PROPERTIES OUTPUT_NAME convmotion EXPORT_NAME convmotion_shared
                                                   VERSION ${PROJECT_VERSION} SOVERSION ${CONVMOTION_SOVERSION})
target_link_options(convmotion_shared PRIVATE -Wl,--no-undefined)
add_library(convmotion::convmotion ALIAS convmotion_shared)
add_library(convmotion::convmotion_shared ALIAS convmotion_shared)
add_library(convmotion::convmotion_static ALIAS convmotion)

if(CONVMOTION_BUILD_CLI)
  find_package(CLI11 REQUIRED CONFIG)
  add_executable(motionpred cli/main.cpp cli/atomic_write.cpp cli/predict.cpp cli/info.cpp cli/bench.cpp cli/eval.cpp)
  target_include_directories(motionpred PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(motionpred PRIVATE convmotion CLI11::CLI11 nlohmann_json::nlohmann_json
                                           PkgConfig::OPENBLAS convmotion_warnings)
endif()

if(CONVMOTION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(CONVMOTION_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(cmake/install.cmake)
