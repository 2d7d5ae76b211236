# data_io: readers and writers that turn files into small value types and back.
# It is split into areas (src/<area>/), each a static library of its own, so
# that the fuzz build can take the parsers without VTK, and so that a change in
# one area does not rebuild the others. respira::data_io links them all.
#
#   area     what                                   heavy deps
#   common   errors, atomic writes, units, text      -
#   mesh     OBJ/OFF/STL/PLY/VTK-legacy, checks      -
#   nifti    NIfTI-1/2 read/write, size guard        nifticlib, zlib
#   markers  C3D, TRC, marker CSV, curves CSV         -
#   vtk      VTK XML PolyData, PVD, iso-surfaces     VTK
#   scene    JSON scene loader, monitor writers      nlohmann-json, sim, vtk
function(respira_data_io_area area)
  cmake_parse_arguments(ARG "" "" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${area}/*.cpp)
  if(NOT _src)
    set(_src ${CMAKE_CURRENT_SOURCE_DIR}/src/empty.cpp)
  endif()
  add_library(respira_data_io_${area} STATIC ${_src})
  target_include_directories(respira_data_io_${area} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(respira_data_io_${area} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  respira_warnings(respira_data_io_${area})
  set_target_properties(respira_data_io_${area} PROPERTIES EXPORT_NAME data_io_${area})
  set_property(GLOBAL APPEND PROPERTY RESPIRA_EXPORTED_TARGETS respira_data_io_${area})
endfunction()

respira_data_io_area(common PUBLIC_DEPS Eigen3::Eigen)
respira_data_io_area(mesh PUBLIC_DEPS respira_data_io_common)
respira_data_io_area(nifti PUBLIC_DEPS respira_data_io_common PRIVATE_DEPS respira_nifticlib ZLIB::ZLIB)
respira_data_io_area(markers PUBLIC_DEPS respira_data_io_common)

if(RESPIRA_FUZZ)
  return()
endif()

find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel CommonExecutionModel
  FiltersCore FiltersGeneral FiltersModeling ImagingCore ImagingGeneral ImagingStencil IOXML IOLegacy)
respira_data_io_area(vtk PUBLIC_DEPS respira_data_io_common respira_data_io_mesh respira_data_io_nifti
  PRIVATE_DEPS ${VTK_LIBRARIES})
respira_data_io_area(scene PUBLIC_DEPS respira_data_io_common respira_data_io_mesh respira_data_io_vtk
  respira::sim PRIVATE_DEPS nlohmann_json::nlohmann_json)

respira_module(data_io PUBLIC_DEPS respira_data_io_common respira_data_io_mesh respira_data_io_nifti
  respira_data_io_markers respira_data_io_vtk respira_data_io_scene)
