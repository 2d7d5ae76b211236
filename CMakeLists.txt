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
option(RESPIRA_BUILD_EXAMPLES "Build the examples in examples/" ON)
# Instruction set. "auto" compiles for x86-64-v3 (AVX2, FMA: Haswell, Zen and
# later) when the build machine has it -- the simulator's packed kernels are
# about 25% faster -- and for the compiler's default otherwise. Set
# RESPIRA_ARCH=default for binaries that must run on older CPUs, or native.
# Floating-point contraction stays off (ISO C++ mode), so results do not
# depend on the choice beyond round-off of vectorised library code.
set(RESPIRA_ARCH "auto" CACHE STRING "auto, x86-64-v3, native or default")
option(RESPIRA_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# The fuzz build compiles only the parsers (no VTK, PCL or CGAL) with clang's
# libFuzzer; see fuzz/CMakeLists.txt and scripts/fuzz.sh.
option(RESPIRA_FUZZ "Build only the parser libraries and the libFuzzer targets (clang)" OFF)

# ccache, when installed, makes rebuilds and parallel work trees cheap (the
# PCL and VTK translation units take 10-15 s each). Off with -DRESPIRA_CCACHE=OFF.
option(RESPIRA_CCACHE "Use ccache when it is installed" ON)
find_program(RESPIRA_CCACHE_PROGRAM ccache)
if(RESPIRA_CCACHE AND RESPIRA_CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${RESPIRA_CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${RESPIRA_CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RespiraHelpers)

if(RESPIRA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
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

if(RESPIRA_ARCH STREQUAL "auto")
  include(CheckCXXSourceRuns)
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                        RESPIRA_CPU_HAS_X86_64_V3)
  if(RESPIRA_CPU_HAS_X86_64_V3)
    add_compile_options(-march=x86-64-v3)
  endif()
elseif(RESPIRA_ARCH STREQUAL "x86-64-v3" OR RESPIRA_ARCH STREQUAL "native")
  add_compile_options(-march=${RESPIRA_ARCH})
elseif(NOT RESPIRA_ARCH STREQUAL "default")
  message(FATAL_ERROR "RESPIRA_ARCH must be auto, x86-64-v3, native or default (got '${RESPIRA_ARCH}')")
endif()

add_subdirectory(sim)
add_subdirectory(data_io)
add_subdirectory(phantoms)

find_package(Ceres 2 REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(registration)
add_subdirectory(calibration)
add_subdirectory(report)
# pipeline (respira fit) after every module it ties together, report included.
add_subdirectory(pipeline)
if(RESPIRA_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(RESPIRA_BUILD_EXAMPLES)
  add_subdirectory(examples)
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
