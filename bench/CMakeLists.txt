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
  # Benchmarks named *trunk* write their scene with the respira program.
  if(_n MATCHES "trunk" AND TARGET respira)
    add_dependencies(${_n} respira)
    target_compile_definitions(${_n} PRIVATE RESPIRA_CLI="$<TARGET_FILE:respira>")
  elseif(_n MATCHES "trunk")
    set_target_properties(${_n} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
  respira_warnings(${_n})
endforeach()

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
