# registration: piecewise rigid/elastic registration of the generic trunk to
# subject data (markers, MRI surfaces). Ceres, nanoflann (header-only,
# Debian libnanoflann-dev) and CGAL (header-only: self-intersection checks of
# the subject meshes) stay inside src/*.cpp.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
find_path(RESPIRA_NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_package(CGAL REQUIRED)
respira_module(registration SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io
  PRIVATE_DEPS Ceres::ceres CGAL::CGAL)
target_include_directories(respira_registration PRIVATE $<BUILD_INTERFACE:${RESPIRA_NANOFLANN_INCLUDE_DIR}>)
