# Test code is glue around the libraries (built -O3): at -O1 it compiles about 35 % faster, and
# its results are the same bits (no -march: x86-64 has no FMA to contract into). CI time.
add_compile_options($<$<CONFIG:Release>:-O1>)

find_package(GTest REQUIRED)
find_package(orocos_kdl REQUIRED)  # independent dynamics oracle, tests only
include(GoogleTest)

# One test program per source folder, mirroring it.
add_executable(test_core
  core/test_robot.cpp core/test_camera.cpp core/test_law.cpp core/test_format.cpp
  core/test_history.cpp core/test_controller.cpp core/test_held_flow.cpp)
target_include_directories(test_core PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(test_core PRIVATE uvs_core uvs_io ${orocos_kdl_LIBRARIES} GTest::gtest_main)
gtest_discover_tests(test_core DISCOVERY_TIMEOUT 60)

# io alone: scenario parsing, CSV, output folders. It links uvs_io only, and io_links_no_solver
# checks that this pulls in no solver library (issue 12: a format's owner is its module).
add_executable(test_io io/test_scenario.cpp io/test_input_limits.cpp io/test_output_dir.cpp)
target_link_libraries(test_io PRIVATE uvs_io GTest::gtest_main)
# Every shared library on the link line recorded (the toolchain's default --as-needed would drop
# those no object uses), so that ldd shows what linking uvs_io brings, used or not.
target_link_options(test_io PRIVATE "LINKER:--no-as-needed")
target_include_directories(test_io PRIVATE ${CMAKE_SOURCE_DIR})
gtest_discover_tests(test_io DISCOVERY_TIMEOUT 60)
add_test(NAME io_links_no_solver
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:test_io> -DIO_DIR=${CMAKE_SOURCE_DIR}/io
          -P ${CMAKE_CURRENT_SOURCE_DIR}/io/NoSolverLibraries.cmake)

add_executable(test_sim sim/test_simulate.cpp sim/test_controller_loop.cpp sim/test_sampled_integrators.cpp
  sim/test_gamma.cpp sim/test_jacobian.cpp)
target_link_libraries(test_sim PRIVATE uvs_sim uvs_verify uvs_io GTest::gtest_main)
target_include_directories(test_sim PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(test_sim PRIVATE UVS_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/sim/data")
gtest_discover_tests(test_sim DISCOVERY_TIMEOUT 60)

add_executable(test_identify identify/test_identify.cpp identify/test_two_stream.cpp identify/test_log.cpp
  identify/test_stream_log.cpp identify/test_identify_output.cpp)
target_link_libraries(test_identify PRIVATE uvs_identify GTest::gtest_main)
target_include_directories(test_identify PRIVATE ${CMAKE_SOURCE_DIR})
gtest_discover_tests(test_identify DISCOVERY_TIMEOUT 60)

add_executable(test_verify verify/test_verify.cpp verify/test_certificate.cpp)
# Interval operations under directed rounding (verify/interval.hpp).
set_source_files_properties(verify/test_certificate.cpp PROPERTIES COMPILE_OPTIONS "-frounding-math")
target_link_libraries(test_verify PRIVATE uvs_verify uvs_io GTest::gtest_main)
target_include_directories(test_verify PRIVATE ${CMAKE_SOURCE_DIR})
gtest_discover_tests(test_verify DISCOVERY_TIMEOUT 60)

add_executable(test_tune tune/test_tune.cpp tune/test_tune_io.cpp)
target_link_libraries(test_tune PRIVATE uvs_tune uvs_io GTest::gtest_main)
gtest_discover_tests(test_tune DISCOVERY_TIMEOUT 60)

add_executable(test_reports reports/test_report.cpp reports/test_report_figures.cpp)
target_link_libraries(test_reports PRIVATE uvs_reports uvs_tune uvs_verify uvs_identify uvs_io GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(test_reports DISCOVERY_TIMEOUT 60)

add_executable(test_cli cli/test_cli.cpp cli/test_cli_safety.cpp cli/test_cli_limits.cpp cli/test_cli_streams.cpp)
target_compile_definitions(test_cli PRIVATE UVS_EXE="$<TARGET_FILE:uvs>"
                           UVS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(test_cli PRIVATE uvs_io GTest::gtest_main)
target_include_directories(test_cli PRIVATE ${CMAKE_SOURCE_DIR})
add_dependencies(test_cli uvs)
gtest_discover_tests(test_cli DISCOVERY_TIMEOUT 60)

if(TARGET robot_loop)
  add_test(NAME example_robot_loop COMMAND robot_loop)
  set_tests_properties(example_robot_loop PROPERTIES TIMEOUT 300)
endif()

# The install tree: a consumer project builds and runs against `cmake --install`'s prefix.
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_BINARY_DIR}/install-test -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
          -P ${CMAKE_SOURCE_DIR}/cmake/RunConsumer.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)

# uvs campaign: the distributions, the statistics, and the command end to end (threads,
# shards, MPI when built with it).
add_executable(test_campaigns campaigns/test_vary.cpp campaigns/test_plan.cpp campaigns/test_campaign_cli.cpp)
target_compile_definitions(test_campaigns PRIVATE UVS_EXE="$<TARGET_FILE:uvs>" UVS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(MPI_CXX_FOUND AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(test_campaigns PRIVATE UVS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
target_link_libraries(test_campaigns PRIVATE uvs_campaigns uvs_io nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_campaigns PRIVATE ${CMAKE_SOURCE_DIR})
add_dependencies(test_campaigns uvs)
gtest_discover_tests(test_campaigns DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
