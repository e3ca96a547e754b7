# A tiny project that uses an installed HES the way regulator tooling would.
cmake_minimum_required(VERSION 3.18)
project(hes_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(hes 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hes::core)
