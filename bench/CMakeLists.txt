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
  # Benchmarks named *trunk* build the trunk in-process (the phantoms library).
  if(_n MATCHES "trunk")
    target_link_libraries(${_n} PRIVATE respira::phantoms)
  endif()
  respira_warnings(${_n})
endforeach()
