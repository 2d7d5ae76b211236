# calibration: Ceres-based calibration of LAF stiffnesses through the templated
# simulator (ceres::Jet).
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(calibration SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io Ceres::ceres)
