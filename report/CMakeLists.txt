# report: the quantitative error report of a fit run directory (issue 11):
# report.html (self-contained, inline SVG), report.json, CSV tables and VTK
# files. Reads only the files of a run directory (docs: FIT_CONTRACT run
# layout), so `respira report DIR` rebuilds it. Point-to-surface distances use
# sim::SurfaceSearch (a BVH); VTK output goes through data_io. The JSON helpers of the scene loader
# (data_io/src/scene/json_node.h) are shared so that errors read like scene errors.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(report SOURCES ${_src} PUBLIC_DEPS respira::data_io
               PRIVATE_DEPS respira::registration respira::calibration nlohmann_json::nlohmann_json)
target_include_directories(respira_report PRIVATE ${PROJECT_SOURCE_DIR}/data_io/src)
