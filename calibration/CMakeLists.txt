# calibration: Ceres-based calibration of scene parameters through the
# templated simulator (ceres::Jet). The scene loader's strict JSON reader
# (respira/data_io/json_node.h) is shared so that configuration errors read
# like scene errors. The marker data kind reuses registration's placement maps.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(calibration SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io respira::registration
               Ceres::ceres PRIVATE_DEPS nlohmann_json::nlohmann_json)
