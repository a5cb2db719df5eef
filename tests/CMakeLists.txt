find_package(GTest REQUIRED)
include(GoogleTest)

# Internal test helpers and every test file in one binary per area.
add_library(convmotion_testing STATIC testing.cpp)
target_include_directories(convmotion_testing PUBLIC ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(convmotion_testing PUBLIC convmotion GTest::gtest PkgConfig::OPENBLAS
                                                nlohmann_json::nlohmann_json convmotion_warnings)
target_compile_definitions(convmotion_testing PUBLIC
  CONVMOTION_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
  CONVMOTION_MOTIONPRED="$<$<TARGET_EXISTS:motionpred>:$<TARGET_FILE:motionpred>>")

function(convmotion_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE convmotion_testing GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

convmotion_test(test_kernels test_kernels.cpp)
convmotion_test(test_loader test_loader.cpp)
convmotion_test(test_parity test_parity.cpp)
convmotion_test(test_csv test_csv.cpp)
# The evaluation protocol; reads the CMU test data from ../shared/data (CI has it there too).
get_filename_component(CONVMOTION_CMU_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data/cmu_mocap" ABSOLUTE)
convmotion_test(test_eval test_eval.cpp)
target_compile_definitions(test_eval PRIVATE CONVMOTION_CMU_DATA_DIR="${CONVMOTION_CMU_DATA_DIR}"
                                             CONVMOTION_REPO_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET motionpred)
  add_dependencies(test_eval motionpred)
endif()
if(TARGET motionpred)
  convmotion_test(test_cli test_cli.cpp)
  add_dependencies(test_cli motionpred)
  convmotion_test(test_bench_cli test_bench_cli.cpp)
  add_dependencies(test_bench_cli motionpred)
endif()
