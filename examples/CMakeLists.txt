# envrecon's examples: a project of its own that uses the installed package,
# as another project's CMakeLists.txt would:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/where/envrecon/is/installed
#   cmake --build build-examples
cmake_minimum_required(VERSION 3.25)
project(envrecon_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(envrecon 0.1 REQUIRED)

# 1. Read a cloud (or a dataset), reconstruct it, print the planes.
add_executable(reconstruct_planes reconstruct_planes.cpp)
target_link_libraries(reconstruct_planes PRIVATE envrecon::recon)

# 2. Simulate a scene with the virtual tilting SICK, reconstruct it, score it.
add_executable(simulate_and_score simulate_and_score.cpp)
target_link_libraries(simulate_and_score PRIVATE envrecon::eval envrecon::sim envrecon::recon)
