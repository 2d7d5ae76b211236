# pipeline: the fit-to-subject workflows (issue 11) on top of data_io,
# phantoms, registration, calibration and report: the fit configuration and
# run (fit), the synthetic subject and the demo (demo), cohorts (cohort).
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_pipeline_deps respira::data_io respira::phantoms respira::registration respira::calibration)
if(TARGET respira::report)
  list(APPEND _pipeline_deps respira::report)
endif()
respira_module(pipeline SOURCES ${_src} PUBLIC_DEPS ${_pipeline_deps}
               PRIVATE_DEPS nlohmann_json::nlohmann_json)
