# Google Benchmark programs; figures go to BENCHMARKS.md with the command used.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  add_executable(${_n} ${_b})
  # Benchmarks named sim_* need only the simulator (no VTK link time).
  if(_n MATCHES "^sim_")
    target_link_libraries(${_n} PRIVATE respira::sim benchmark::benchmark)
  else()
    target_link_libraries(${_n} PRIVATE respira::sim respira::data_io benchmark::benchmark)
  endif()
  target_compile_definitions(${_n} PRIVATE RESPIRA_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  # Benchmarks named *trunk* build the trunk in-process (the phantoms library),
  # and so does sim_jet_bench (Jet against double steps on the trunk).
  if(_n MATCHES "trunk" OR _n STREQUAL "sim_jet_bench")
    target_link_libraries(${_n} PRIVATE respira::phantoms respira::data_io)
  endif()
  if(_n STREQUAL "sim_jet_bench")
    target_link_libraries(${_n} PRIVATE Ceres::ceres)
  endif()
  respira_warnings(${_n})
endforeach()
# registration_bench: the rigid stage beside PCL's ICP and GICP, and Open3D's
# point-to-plane ICP where Debian's libopen3d-dev is found (optional); the
# twin-experiment generator of the tests makes its subjects.
if(TARGET registration_bench)
  find_package(GTest QUIET)
  target_link_libraries(registration_bench PRIVATE respira::registration GTest::gtest)
  target_include_directories(registration_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  if(TARGET respira)
    add_dependencies(registration_bench respira)
    target_compile_definitions(registration_bench PRIVATE RESPIRA_CLI="$<TARGET_FILE:respira>")
  endif()
  find_package(PCL QUIET COMPONENTS common kdtree search registration)
  if(PCL_FOUND)
    target_include_directories(registration_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_link_libraries(registration_bench PRIVATE ${PCL_LIBRARIES})
    target_compile_definitions(registration_bench PRIVATE RESPIRA_BENCH_HAVE_PCL=1)
    # PCL instantiates Eigen's float Umeyama, which GCC 12 flags (-Warray-bounds) inside Eigen.
    target_compile_options(registration_bench PRIVATE -Wno-array-bounds)
  endif()
  find_package(Open3D QUIET)
  if(Open3D_FOUND)
    target_link_libraries(registration_bench PRIVATE Open3D::Open3D)
    target_compile_definitions(registration_bench PRIVATE RESPIRA_BENCH_HAVE_OPEN3D=1)
  endif()
endif()

# calibration_bench: the twin trunk fit (exact vs central vs forward
# derivatives); writes its trunk with the respira program.
if(TARGET calibration_bench)
  target_link_libraries(calibration_bench PRIVATE respira::calibration nlohmann_json::nlohmann_json)
  if(TARGET respira)
    add_dependencies(calibration_bench respira)
    target_compile_definitions(calibration_bench PRIVATE RESPIRA_CLI="$<TARGET_FILE:respira>")
  else()
    set_target_properties(calibration_bench PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endif()
