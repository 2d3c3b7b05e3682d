cmake_minimum_required(VERSION 3.18)
project(uvs VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The libraries are static by default and position independent: the Python module and a
# user's shared library can link them.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(UVS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(UVS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(UVS_BUILD_FUZZ "Build the libFuzzer targets of fuzz/ (clang only)" OFF)

# Every dependency is a Debian package (scripts/install-deps), found, never fetched.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# The CLI's verbs are glue: parsing, files, calls into the libraries, which do the arithmetic.
# This flag, when set, replaces the build type's optimisation for the uvs executable's own
# sources only. make asan sets -O0: in the sanitizer tree they then compile ~35 % faster (CI's
# sanitizer budget, issue 11) and the CLI runs take 1 s longer; ASan misses nothing at -O0.
# (The tests, measured the same way, lost at run time what they gained: 16 s -> 55 s of ctest.)
set(UVS_CLI_OPTIMIZATION "" CACHE STRING "Optimisation flag for the uvs executable's own sources (e.g. -O0); empty: the build type's")

# libFuzzer (fuzz/): every library gets the coverage instrumentation the fuzzer steers by;
# only the fuzz executables link libFuzzer's main. Sanitizers come from CMAKE_CXX_FLAGS
# (make asan: one clang tree for the sanitizer tests and the fuzzers).
if(UVS_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "UVS_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ---- core: the mathematics of shared/spec/adaptive-law.md, no files, no solvers
add_library(uvs_core
  core/robot.cpp core/camera.cpp core/features.cpp core/law.cpp core/inspect.cpp core/rank.cpp
  core/history.cpp core/controller.cpp core/held_flow.cpp)
target_include_directories(uvs_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/uvs>)
find_package(LAPACK REQUIRED)  # dgesvd: the history's 12 x 12 singular values (core/history.cpp)
target_link_libraries(uvs_core PUBLIC Eigen3::Eigen PRIVATE LAPACK::LAPACK)

# ---- io: the scenario TOML (presets compiled in, --set), the CSV and JSON primitives, atomic
# files and output folders. No solver library: each module's output format lives in the module
# (sim/sim_output, identify/log_io, ...), which links this (core <- io <- modules).
file(GLOB UVS_PRESETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.toml)
set(UVS_PRESETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/presets_data.cpp)
add_custom_command(
  OUTPUT ${UVS_PRESETS_CPP}
  COMMAND ${CMAKE_COMMAND} -DPRESET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/scenarios -DOUTPUT=${UVS_PRESETS_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedPresets.cmake
  DEPENDS ${UVS_PRESETS} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedPresets.cmake
  COMMENT "Embedding scenario presets" VERBATIM)
add_library(uvs_io io/scenario_io.cpp io/scenario_sections.cpp io/scenario_toml.cpp io/atomic_file.cpp io/json_io.cpp io/csv_io.cpp io/output_dir.cpp
  ${UVS_PRESETS_CPP})
target_compile_definitions(uvs_io PRIVATE UVS_VERSION="${PROJECT_VERSION}")
if(UVS_BUILD_FUZZ)
  # The TOML parser compiled into uvs_io (header-only mode) rather than Debian's shared
  # library, so that it is instrumented: the fuzzer steers by its branches, ASan sees its bugs.
  get_target_property(UVS_TOML_INCLUDE tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(uvs_io PRIVATE ${UVS_TOML_INCLUDE})
  # toml++ 3.3.0 asserts a precondition its parser breaks on headers such as "[\n[" (fixed
  # upstream, marzer/tomlplusplus#301); the code after it reports the error properly, so the
  # assertion is off here, as in Debian's release library (fuzz/regressions/scenario/known/).
  target_compile_definitions(uvs_io PRIVATE TOML_HEADER_ONLY=1)
  target_compile_options(uvs_io PRIVATE "-DTOML_ASSERT(expr)=((void)0)")  # a function-like macro
  target_link_libraries(uvs_io PUBLIC uvs_core nlohmann_json::nlohmann_json)
else()
  target_link_libraries(uvs_io PUBLIC uvs_core nlohmann_json::nlohmann_json PRIVATE tomlplusplus::tomlplusplus)
endif()

# ---- sim: the closed loop under CVODES (BDF) and ARKODE (explicit Runge-Kutta)
find_package(SUNDIALS REQUIRED)
find_package(Ceres REQUIRED)  # ceres::Jet for the exact Jacobian (header only use here)
add_library(uvs_sim sim/simulate.cpp sim/integrate.cpp sim/steppers.cpp sim/split_stepper.cpp sim/outputs.cpp sim/jacobian.cpp
  sim/budget.cpp sim/plant.cpp sim/schur_solver.cpp sim/sim_output.cpp)
target_link_libraries(uvs_sim PUBLIC uvs_core uvs_io
  PRIVATE SUNDIALS::cvodes_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared Ceres::ceres)

# ---- identify: batch identification of theta with Ceres
add_library(uvs_identify identify/identify.cpp identify/robust_start.cpp identify/interpolation.cpp
  identify/two_stream.cpp identify/log_io.cpp identify/stream_log_io.cpp identify/identify_output.cpp)
target_link_libraries(uvs_identify PUBLIC uvs_core uvs_io PRIVATE Ceres::ceres)

# ---- verify: numeric checks of the proofs
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(Boost 1.71 REQUIRED)  # Boost.Interval (header only): the certificate's proven bound
add_library(uvs_verify verify/lyapunov.cpp verify/verify.cpp verify/certificate.cpp verify/boundary_search.cpp
  verify/branch_and_bound.cpp verify/verify_output.cpp)
target_link_libraries(uvs_verify PUBLIC uvs_sim uvs_io Boost::headers PRIVATE PkgConfig::IPOPT Ceres::ceres)
# Directed rounding: the compiler must not fold or move floating point operations across the
# rounding-mode switches (verify/interval.hpp).
set_source_files_properties(verify/branch_and_bound.cpp PROPERTIES COMPILE_OPTIONS "-frounding-math")

# ---- campaigns: Monte-Carlo runs of simulate (+ verify), over threads and MPI ranks
# MPI is optional (Debian's Open MPI, scripts/install-deps): without it the build works and
# `uvs campaign` started by mpirun says MPI is absent.
find_package(Threads REQUIRED)
option(UVS_WITH_MPI "Use MPI for uvs campaign / tune when found" ON)
if(UVS_WITH_MPI)
  # The C API from C++ (the project enables only CXX); the deprecated C++ bindings skipped.
  set(MPI_CXX_SKIP_MPICXX TRUE)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
add_library(uvs_campaigns campaigns/vary.cpp campaigns/campaign.cpp campaigns/execute.cpp campaigns/campaign_io.cpp)
target_link_libraries(uvs_campaigns PUBLIC uvs_sim uvs_io PRIVATE uvs_verify Threads::Threads)
set(UVS_CONFIG_MPI FALSE)  # for uvsConfig.cmake (cmake/Install.cmake)
if(MPI_CXX_FOUND)
  set(UVS_CONFIG_MPI TRUE)
  target_link_libraries(uvs_campaigns PRIVATE MPI::MPI_CXX)
  target_compile_definitions(uvs_campaigns PRIVATE UVS_HAVE_MPI=1)
  message(STATUS "uvs campaign: MPI found (${MPI_CXX_LIBRARIES}; ${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "uvs campaign: MPI not found, threads only")
endif()

# ---- tune: gains by NLopt over many simulations
find_package(NLopt REQUIRED)
find_package(Threads REQUIRED)
add_library(uvs_tune tune/tune.cpp tune/tune_io.cpp)
target_link_libraries(uvs_tune PUBLIC uvs_sim uvs_io PRIVATE uvs_campaigns uvs_verify NLopt::nlopt Threads::Threads)

# ---- reports: pages and figures from what the others wrote
add_library(uvs_reports reports/report.cpp reports/report_figures.cpp reports/figure_script.cpp reports/campaign_report.cpp)
target_link_libraries(uvs_reports PUBLIC uvs_io PRIVATE uvs_campaigns nlohmann_json::nlohmann_json)

# ---- cli: the uvs executable
add_executable(uvs cli/main.cpp cli/cli.cpp cli/model_cmd.cpp cli/simulate_cmd.cpp cli/identify_cmd.cpp
  cli/verify_cmd.cpp cli/tune_cmd.cpp cli/report_cmd.cpp cli/campaign_cmd.cpp cli/presets_cmd.cpp)
# MPI first on the link line: Ipopt's sequential MUMPS (libdmumps_seq) defines stub MPI_Init,
# MPI_Comm_rank and MPI_Finalize; were it searched first, every rank would be rank 0.
if(MPI_CXX_FOUND)
  target_link_libraries(uvs PRIVATE MPI::MPI_CXX)
endif()
target_link_libraries(uvs PRIVATE uvs_reports uvs_io uvs_sim uvs_identify uvs_verify uvs_tune uvs_campaigns uvs_core CLI11::CLI11 Ceres::ceres)
target_compile_options(uvs PRIVATE ${UVS_CLI_OPTIMIZATION})

include(cmake/Install.cmake)

# ---- examples/: programs a user starts from; each checks its own result (ctest example_*)
option(UVS_BUILD_EXAMPLES "Build the examples" ON)
if(UVS_BUILD_EXAMPLES)
  add_executable(robot_loop examples/robot_loop.cpp)
  target_link_libraries(robot_loop PRIVATE uvs_sim uvs_io uvs_core)
endif()

if(UVS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UVS_BUILD_TESTS OR UVS_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- python: `import uvs`, a pybind11 module over the same libraries (beside cli; after
# enable_testing(), for its tests). Optional: without Debian's python3-dev, pybind11-dev and
# python3-numpy the build goes on without it.
# Not in the fuzz/sanitizer tree (make asan): the module is tested in the release tree only.
option(UVS_BUILD_PYTHON "Build the Python module (python/) when pybind11 and python3 are found" ON)
if(UVS_BUILD_PYTHON AND NOT UVS_BUILD_FUZZ)
  add_subdirectory(python)
elseif(UVS_BUILD_FUZZ)
  message(STATUS "uvs python: not built (UVS_BUILD_FUZZ tree)")
else()
  message(STATUS "uvs python: not built (UVS_BUILD_PYTHON=OFF)")
endif()
if(UVS_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
