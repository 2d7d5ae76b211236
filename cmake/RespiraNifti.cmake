# Debian 12's NIFTIConfig.cmake points at /usr/lib/libznz.so.3.0.0, which does
# not exist, so niftiio and znz are found by hand and wrapped in an imported
# target. The exported respiraConfig.cmake includes this same file with
# RESPIRA_NIFTI_OPTIONAL set (then a missing niftiio only leaves the target
# undefined: consumers of respira::sim alone do not need it).
if(RESPIRA_NIFTI_OPTIONAL)
  find_path(RESPIRA_NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti)
  find_library(RESPIRA_NIFTIIO_LIBRARY niftiio)
  find_library(RESPIRA_ZNZ_LIBRARY znz)
  if(NOT RESPIRA_NIFTI_INCLUDE_DIR OR NOT RESPIRA_NIFTIIO_LIBRARY OR NOT RESPIRA_ZNZ_LIBRARY OR NOT ZLIB_FOUND)
    return()
  endif()
else()
  find_path(RESPIRA_NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
  find_library(RESPIRA_NIFTIIO_LIBRARY niftiio REQUIRED)
  find_library(RESPIRA_ZNZ_LIBRARY znz REQUIRED)
  if(NOT ZLIB_FOUND)
    find_package(ZLIB REQUIRED)
  endif()
endif()
if(NOT TARGET respira_nifticlib)
  add_library(respira_nifticlib INTERFACE IMPORTED)
  set_target_properties(respira_nifticlib PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${RESPIRA_NIFTI_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${RESPIRA_NIFTIIO_LIBRARY};${RESPIRA_ZNZ_LIBRARY};ZLIB::ZLIB;m")
endif()
