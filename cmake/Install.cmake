# The public library: `cmake --install` ships the uvs libraries, the `uvs` executable, the
# public headers as <uvs/MODULE/HEADER.hpp>, an exported CMake package (find_package(uvs CONFIG)
# gives uvs::uvs and uvs::core, uvs::sim, ...) and uvs.pc for pkg-config.
#
# Headers include each other as "core/robot.hpp", so the package puts both include/ (for
# <uvs/...>) and include/uvs (for uvs's own includes) on its users' include path.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(UVS_MODULE_TARGETS uvs_core uvs_sim uvs_identify uvs_verify uvs_tune uvs_io uvs_reports)
foreach(t IN LISTS UVS_MODULE_TARGETS)
  string(REPLACE "uvs_" "" short "${t}")
  set_target_properties(${t} PROPERTIES EXPORT_NAME ${short})
  add_library(uvs::${short} ALIAS ${t})
endforeach()
add_library(uvs_all INTERFACE)
set_target_properties(uvs_all PROPERTIES EXPORT_NAME uvs)
target_link_libraries(uvs_all INTERFACE ${UVS_MODULE_TARGETS})
add_library(uvs::uvs ALIAS uvs_all)

# The contract: what a second program needs. Everything else (solver handles, test-only law
# variants, report internals) stays in the source tree.
set(UVS_PUBLIC_HEADERS
  core/types.hpp core/robot.hpp core/camera.hpp core/features.hpp core/law.hpp
  core/history.hpp core/rank.hpp core/scenario.hpp core/inspect.hpp core/format.hpp
  ${UVS_EXTRA_PUBLIC_HEADERS}
  sim/simulate.hpp sim/budget.hpp sim/closed_loop.hpp sim/noise.hpp
  identify/identify.hpp
  verify/verify.hpp verify/lyapunov.hpp
  tune/tune.hpp
  io/errors.hpp io/scenario_io.hpp io/csv_io.hpp io/json_io.hpp io/json_util.hpp
  io/atomic_file.hpp io/output_dir.hpp io/log_io.hpp io/sim_output.hpp
  io/identify_output.hpp io/verify_output.hpp io/tune_io.hpp
  reports/report.hpp)
list(REMOVE_DUPLICATES UVS_PUBLIC_HEADERS)
foreach(h IN LISTS UVS_PUBLIC_HEADERS)
  get_filename_component(dir "${h}" DIRECTORY)
  install(FILES ${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/uvs/${dir} COMPONENT dev)
endforeach()

install(TARGETS ${UVS_MODULE_TARGETS} uvs_all EXPORT uvsTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${CMAKE_INSTALL_INCLUDEDIR}/uvs)
install(TARGETS uvs RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT uvsTargets NAMESPACE uvs:: FILE uvsTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uvs COMPONENT dev)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/uvsConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/uvsConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uvs)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/uvsConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uvsConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/uvsConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uvs COMPONENT dev)

# uvs.pc finds its prefix from where it lies, so an install moved or made with --prefix works.
file(RELATIVE_PATH UVS_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(${CMAKE_CURRENT_LIST_DIR}/uvs.pc.in ${CMAKE_CURRENT_BINARY_DIR}/uvs.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uvs.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)

# <uvs/...> in the build tree too (examples and tests include the public form): one link per
# module folder, to the sources.
foreach(dir core sim identify verify tune io reports)
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/include/uvs)
  if(NOT EXISTS ${CMAKE_BINARY_DIR}/include/uvs/${dir})
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${dir} ${CMAKE_BINARY_DIR}/include/uvs/${dir} SYMBOLIC)
  endif()
endforeach()
