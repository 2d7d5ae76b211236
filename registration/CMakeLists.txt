# registration: piecewise rigid/elastic registration of the generic trunk to
# subject data (markers, MRI surfaces). PCL and CGAL stay inside src/*.cpp.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# CGAL (header-only): self-intersection checks of the subject meshes.
find_package(CGAL REQUIRED)
respira_module(registration SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io PRIVATE_DEPS CGAL::CGAL)
