include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
get_property(_targets GLOBAL PROPERTY RESPIRA_EXPORTED_TARGETS)
install(TARGETS ${_targets} EXPORT respiraTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# A module may have no public headers yet (git keeps no empty include/).
foreach(_m sim data_io phantoms registration calibration)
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
