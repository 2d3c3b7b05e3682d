# A second program that uses an installed uvs: what a user's project looks like.
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=/where/uvs/is/installed
cmake_minimum_required(VERSION 3.18)
project(uvs_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(uvs 0.1 CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE uvs::uvs)
