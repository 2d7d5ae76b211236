# report: the quantitative error report of a fit run directory (issue 11):
# report.html (self-contained, inline SVG), report.json, CSV tables and VTK
# files. Reads only the files of a run directory (docs: FIT_CONTRACT run
# layout), so `respira report DIR` rebuilds it. Point-to-surface distances use
# sim::SurfaceSearch (a BVH); VTK output goes through data_io. The scene loader's strict JSON reader
# (respira/data_io/json_node.h) is shared so that errors read like scene errors.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(report SOURCES ${_src} PUBLIC_DEPS respira::data_io
               PRIVATE_DEPS respira::registration respira::calibration nlohmann_json::nlohmann_json)
