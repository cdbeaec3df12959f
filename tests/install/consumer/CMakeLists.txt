# Builds main.cc against an installed mvcap (CMAKE_PREFIX_PATH=<prefix>); tests/install.
cmake_minimum_required(VERSION 3.22)
project(mvcap_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(mvcap 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE mvcap::calibration mvcap::core)
