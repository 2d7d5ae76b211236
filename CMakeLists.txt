# respira: a discrete simulator of the human trunk, linked with imaging and
# optimisation. See docs/ARCHITECTURE.md for how the modules fit together.
cmake_minimum_required(VERSION 3.20)
# C is enabled because VTK's exported VTK::mpi target needs MPI::MPI_C.
project(respira VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RESPIRA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RESPIRA_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(RESPIRA_BUILD_APPS "Build the respira command line" ON)
# Tune for this machine's CPU (AVX2/FMA...): about 15% faster steps, but the
# binaries may not run on another CPU. Off by default.
option(RESPIRA_NATIVE "Compile with -march=native" OFF)
option(RESPIRA_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# The fuzz build compiles only the parsers (no VTK, PCL or CGAL) with clang's
# libFuzzer; see fuzz/CMakeLists.txt and scripts/fuzz.sh.
option(RESPIRA_FUZZ "Build only the parser libraries and the libFuzzer targets (clang)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RespiraHelpers)

if(RESPIRA_NATIVE)
  add_compile_options(-march=native)
endif()
if(RESPIRA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
include(RespiraNifti)   # niftiio/znz by hand: Debian's NIFTIConfig.cmake is broken

if(RESPIRA_FUZZ)
  # Coverage instrumentation for the parser libraries; the fuzz targets add the
  # libFuzzer driver themselves.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -g)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(data_io)
  add_subdirectory(fuzz)
  return()
endif()

add_subdirectory(sim)
add_subdirectory(data_io)

find_package(Ceres 2 REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(registration)
add_subdirectory(calibration)
if(RESPIRA_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RESPIRA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RESPIRA_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(RespiraInstall)
