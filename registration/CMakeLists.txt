# registration: piecewise rigid/elastic registration of the generic trunk to
# subject data (markers, MRI surfaces). PCL and CGAL stay inside src/*.cpp.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(registration SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io)
