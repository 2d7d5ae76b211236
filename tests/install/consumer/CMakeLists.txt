# A consumer of an installed respira: respira::sim only (Eigen, Threads and OpenMP).
cmake_minimum_required(VERSION 3.20)
project(respira_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(respira REQUIRED COMPONENTS sim)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE respira::sim)
