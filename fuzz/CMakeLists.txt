# libFuzzer targets (clang only): the parsers alone, without VTK/PCL/CGAL.
# Run by scripts/fuzz.sh for a bounded time over fuzz/corpus/<target>/.
file(GLOB _fuzzers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(_f ${_fuzzers})
  get_filename_component(_n ${_f} NAME_WE)
  add_executable(${_n} ${_f})
  target_compile_options(${_n} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${_n} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${_n} PRIVATE respira_data_io_mesh respira_data_io_nifti respira_data_io_markers)
endforeach()
