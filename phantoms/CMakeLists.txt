# phantoms: the synthetic scenes (sphere, red blood cell, complex object,
# biceps, the generic trunk) and their rest shapes, built in memory or written
# as DIR/scene.json + meshes. The scene JSON stays inside src/*.cpp.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(phantoms SOURCES ${_src} PUBLIC_DEPS respira::sim respira::data_io
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
