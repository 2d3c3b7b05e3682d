find_package(Ceres REQUIRED)
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE uvs_sim uvs_io benchmark::benchmark Ceres::ceres)
