# A tiny project that uses an installed flexarm through its CMake package.
cmake_minimum_required(VERSION 3.18)
project(flexarm_consumer LANGUAGES CXX)
find_package(flexarm CONFIG REQUIRED)
add_executable(flexarm_consumer main.cpp)
target_link_libraries(flexarm_consumer PRIVATE flexarm::flexarm)
