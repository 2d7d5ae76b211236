# One test executable per module (or data_io area), made of every *_test.cpp in
# its folder: one test file per source file, no list to edit. Each TEST is
# registered with ctest through gtest_discover_tests.
find_package(GTest REQUIRED)
include(GoogleTest)

set(RESPIRA_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

function(respira_test_folder name folder)
  file(GLOB _src CONFIGURE_DEPENDS ${folder}/*_test.cpp)
  if(NOT _src)
    return()
  endif()
  add_executable(${name} ${_src})
  target_link_libraries(${name} PRIVATE ${ARGN} nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    RESPIRA_TEST_DATA_DIR="${RESPIRA_TEST_DATA_DIR}"
    RESPIRA_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(TARGET respira)
    target_compile_definitions(${name} PRIVATE RESPIRA_CLI="$<TARGET_FILE:respira>")
  endif()
  respira_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

respira_test_folder(respira_sim_tests ${CMAKE_CURRENT_SOURCE_DIR}/sim respira::sim Ceres::ceres)
foreach(area common mesh nifti markers vtk scene)
  respira_test_folder(respira_data_io_${area}_tests ${CMAKE_CURRENT_SOURCE_DIR}/data_io/${area} respira_data_io_${area})
endforeach()
respira_test_folder(respira_phantoms_tests ${CMAKE_CURRENT_SOURCE_DIR}/phantoms respira::phantoms)
respira_test_folder(respira_registration_tests ${CMAKE_CURRENT_SOURCE_DIR}/registration respira::registration)
# The twin experiments build the generic trunk with the respira program.
if(TARGET respira_registration_tests AND TARGET respira)
  add_dependencies(respira_registration_tests respira)
endif()
# track_solver_test checks the private tracking solver (registration/src).
if(TARGET respira_registration_tests)
  target_include_directories(respira_registration_tests PRIVATE ${PROJECT_SOURCE_DIR}/registration/src)
endif()
respira_test_folder(respira_calibration_tests ${CMAKE_CURRENT_SOURCE_DIR}/calibration respira::calibration)
# The cast test checks every field of the (private) parameter map.
target_include_directories(respira_calibration_tests PRIVATE ${PROJECT_SOURCE_DIR}/calibration/src)
respira_test_folder(respira_pipeline_tests ${CMAKE_CURRENT_SOURCE_DIR}/pipeline respira::pipeline)
respira_test_folder(respira_report_tests ${CMAKE_CURRENT_SOURCE_DIR}/report respira::report)
target_include_directories(respira_report_tests PRIVATE ${PROJECT_SOURCE_DIR}/report/src)
# The report's page test decodes Chromium's screenshot with OpenCV (scripts/setup.sh: libopencv-dev).
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
target_link_libraries(respira_report_tests PRIVATE opencv_core opencv_imgcodecs)
target_include_directories(respira_report_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
if(TARGET respira)
  add_dependencies(respira_report_tests respira)
endif()
# The pipeline tests run the respira program (import-mri, demo).
if(TARGET respira_pipeline_tests AND TARGET respira)
  add_dependencies(respira_pipeline_tests respira)
endif()
# Command-line tests run the built program; they need it built first.
respira_test_folder(respira_apps_tests ${CMAKE_CURRENT_SOURCE_DIR}/apps respira::data_io)
if(TARGET respira_apps_tests AND TARGET respira)
  add_dependencies(respira_apps_tests respira)
endif()
# The calibration tests write their trunk and sphere scenes with the respira program.
if(TARGET respira_calibration_tests AND TARGET respira)
  add_dependencies(respira_calibration_tests respira)
endif()
add_subdirectory(install)
