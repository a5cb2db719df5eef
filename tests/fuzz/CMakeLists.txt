# Fuzz targets (LLVMFuzzerTestOneInput in fuzz_<name>.cpp), built two ways:
#  - always: fuzz_<name>_replay, the target with a plain main (replay_main.cpp); ctest runs it
#    over the committed seed corpus and every past finding in regressions/<name>/, under
#    whatever sanitizers the build has (scripts/sanitize.sh: ASan + UBSan);
#  - CONVMOTION_FUZZ=ON (clang, the whole build with -fsanitize=fuzzer-no-link,...: see
#    scripts/fuzz.sh): fuzz_<name>, linked with libFuzzer.
option(CONVMOTION_FUZZ "Build the libFuzzer binaries (clang; see scripts/fuzz.sh)" OFF)

foreach(name model csv)
  add_executable(fuzz_${name}_replay fuzz_${name}.cpp replay_main.cpp)
  target_include_directories(fuzz_${name}_replay PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(fuzz_${name}_replay PRIVATE convmotion convmotion_warnings)
  add_test(NAME fuzz_replay_${name}
           COMMAND fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  if(CONVMOTION_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(fuzz_${name} PRIVATE convmotion convmotion_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

# Regenerates corpus/ (not run by the build; see docs/SECURITY.md, "Fuzzing").
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE convmotion_testing)
