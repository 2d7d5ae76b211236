include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
get_property(_targets GLOBAL PROPERTY RESPIRA_EXPORTED_TARGETS)
# The libraries may be built for x86-64-v3 (RESPIRA_ARCH): that -march is a
# directory compile option, never exported, so consumers keep their own. But
# Eigen's alignment follows the instruction set (32 bytes with AVX, 16
# without), and fixed-size Eigen members of respira's types must have one
# layout on both sides, else memory is corrupted (measured: "double free" in
# the install test's consumer). Consumers of the installed package get the
# library's alignment (Eigen's documented way to mix SIMD options); the build
# tree is unchanged.
set(_eigen_align "")
if((RESPIRA_ARCH STREQUAL "auto" AND RESPIRA_CPU_HAS_X86_64_V3) OR RESPIRA_ARCH STREQUAL "x86-64-v3")
  set(_eigen_align 32)
elseif(RESPIRA_ARCH STREQUAL "native")
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS -march=native)
  check_cxx_source_compiles("#ifndef __AVX512F__\n#error no AVX-512\n#endif\nint main() { return 0; }"
                            RESPIRA_NATIVE_HAS_AVX512)
  check_cxx_source_compiles("#ifndef __AVX__\n#error no AVX\n#endif\nint main() { return 0; }"
                            RESPIRA_NATIVE_HAS_AVX)
  unset(CMAKE_REQUIRED_FLAGS)
  if(RESPIRA_NATIVE_HAS_AVX512)
    set(_eigen_align 64)
  elseif(RESPIRA_NATIVE_HAS_AVX)
    set(_eigen_align 32)
  endif()
endif()
if(_eigen_align)
  foreach(_t ${_targets})
    target_compile_definitions(${_t} INTERFACE $<INSTALL_INTERFACE:EIGEN_MAX_ALIGN_BYTES=${_eigen_align}>)
  endforeach()
endif()
install(TARGETS ${_targets} EXPORT respiraTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# A module may have no public headers yet (git keeps no empty include/).
foreach(_m sim data_io phantoms registration calibration report)
  if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/${_m}/include)
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${_m}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endforeach()
install(EXPORT respiraTargets NAMESPACE respira:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/respira)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/respiraConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/respiraConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/respira)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/respiraConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/respiraConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/respiraConfigVersion.cmake
  ${PROJECT_SOURCE_DIR}/cmake/RespiraNifti.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/respira)
