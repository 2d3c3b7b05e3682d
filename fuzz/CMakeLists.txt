# The replay executables are test code: -O1 as tests/ (tests/CMakeLists.txt says why).
add_compile_options($<$<CONFIG:Release>:-O1>)

# Fuzz targets (README "Fuzzing and sanitizers"). Each source defines LLVMFuzzerTestOneInput
# and is built twice:
#   fuzz_NAME    with libFuzzer (clang, -DUVS_BUILD_FUZZ=ON; make fuzz runs them)
#   replay_NAME  with fuzz/replay_main.cpp (any other build with the tests): ctest feeds it the
#                seed corpus fuzz/corpus/NAME and the crash corpus fuzz/regressions/NAME
#                (not their known/ subfolders: inputs of bugs fixed on other branches).
set(UVS_FUZZ_TARGETS scenario log stream_log trajectory evaluations report_json)
set(UVS_FUZZ_LIBS_scenario uvs_io)
set(UVS_FUZZ_LIBS_log uvs_identify uvs_io)
set(UVS_FUZZ_LIBS_stream_log uvs_identify uvs_io)
set(UVS_FUZZ_LIBS_trajectory uvs_reports uvs_verify uvs_identify uvs_sim uvs_io)
set(UVS_FUZZ_LIBS_evaluations uvs_reports uvs_tune uvs_io)
set(UVS_FUZZ_LIBS_report_json uvs_reports uvs_io)

foreach(name IN LISTS UVS_FUZZ_TARGETS)
  if(UVS_BUILD_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${name} PRIVATE ${UVS_FUZZ_LIBS_${name}})
  endif()
  # The replay tests: in the fuzz tree the libFuzzer binary itself runs each input once
  # (-runs=0), so the sanitizer build compiles every target once; elsewhere replay_NAME.
  if(UVS_BUILD_FUZZ)
    set(replay fuzz_${name} -runs=0)
  elseif(UVS_BUILD_TESTS)
    add_executable(replay_${name} fuzz_${name}.cpp replay_main.cpp)
    target_include_directories(replay_${name} PRIVATE ${CMAKE_SOURCE_DIR})
    target_link_libraries(replay_${name} PRIVATE ${UVS_FUZZ_LIBS_${name}})
    set(replay replay_${name})
  endif()
  if(UVS_BUILD_TESTS)
    add_test(NAME Fuzz.${name}.regressions COMMAND ${replay} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    add_test(NAME Fuzz.${name}.corpus COMMAND ${replay} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
endforeach()
