cmake_minimum_required(VERSION 3.25)
project(convmotion VERSION 0.1.0 LANGUAGES C CXX)

option(CONVMOTION_WERROR "Treat compiler warnings as errors" OFF)
option(CONVMOTION_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CONVMOTION_BUILD_CLI "Build the motionpred command-line tool" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Dependencies: Debian packages only (scripts/install-deps.sh), nothing downloaded.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
find_package(nlohmann_json 3 REQUIRED CONFIG)
find_package(Eigen3 3.3 REQUIRED CONFIG)
find_package(Threads REQUIRED)

add_library(convmotion_warnings INTERFACE)
target_compile_options(convmotion_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                                     -Woverloaded-virtual $<$<BOOL:${CONVMOTION_WERROR}>:-Werror>)

add_library(convmotion STATIC
  src/safetensors.cpp
  src/model.cpp
  src/forecaster.cpp
  src/streaming.cpp
  src/csv.cpp
  src/kernels/im2col.cpp
  src/kernels/gemm.cpp
  src/kernels/activation.cpp
  src/kernels/conv_naive.cpp)
add_library(convmotion::convmotion ALIAS convmotion)
target_include_directories(convmotion
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(convmotion PRIVATE PkgConfig::OPENBLAS nlohmann_json::nlohmann_json Eigen3::Eigen
                                         Threads::Threads $<BUILD_INTERFACE:convmotion_warnings>)
target_compile_definitions(convmotion PUBLIC CONVMOTION_VERSION="${PROJECT_VERSION}")

if(CONVMOTION_BUILD_CLI)
  find_package(CLI11 REQUIRED CONFIG)
  add_executable(motionpred cli/main.cpp cli/atomic_write.cpp cli/predict.cpp cli/info.cpp)
  target_include_directories(motionpred PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(motionpred PRIVATE convmotion CLI11::CLI11 nlohmann_json::nlohmann_json
                                           PkgConfig::OPENBLAS convmotion_warnings)
endif()

if(CONVMOTION_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
