# pipeline: the fit-to-subject workflow (issue 11): `respira fit`'s stages, the
# synthetic demo subject, cohorts. Library code only; apps/ holds the commands.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_pipeline_deps respira::data_io respira::phantoms respira::registration respira::calibration)
if(TARGET respira::report)
  list(APPEND _pipeline_deps respira::report)
endif()
respira_module(pipeline SOURCES ${_src} PUBLIC_DEPS ${_pipeline_deps} PRIVATE_DEPS nlohmann_json::nlohmann_json)
