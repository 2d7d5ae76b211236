# Google Benchmark programs; figures go to BENCHMARKS.md with the command used.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  add_executable(${_n} ${_b})
  target_link_libraries(${_n} PRIVATE respira::sim respira::data_io benchmark::benchmark)
  target_compile_definitions(${_n} PRIVATE RESPIRA_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  respira_warnings(${_n})
endforeach()
