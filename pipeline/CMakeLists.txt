# pipeline: `respira fit`, the fit-to-subject pipeline (import, registration,
# calibration, simulation, report as stages of one run directory), the demo's
# synthetic subject and cohorts. The scene loader's strict JSON reader
# (respira/data_io/json_node.h) is shared so that fit-config errors read
# like scene errors. OpenSSL hashes the inputs (provenance.json).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_deps respira::sim respira::data_io respira::phantoms respira::registration respira::calibration)
if(TARGET respira::report)
  list(APPEND _deps respira::report)
endif()
respira_module(pipeline SOURCES ${_src} PUBLIC_DEPS ${_deps} nlohmann_json::nlohmann_json
               PRIVATE_DEPS OpenSSL::Crypto)
target_compile_definitions(respira_pipeline PRIVATE RESPIRA_PIPELINE_VERSION="${PROJECT_VERSION}")
