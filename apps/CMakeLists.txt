# The respira command line. One file per sub-command in commands/ (the phantoms: commands/phantom/).
file(GLOB_RECURSE _cmds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(respira main.cpp ${_cmds})
target_include_directories(respira PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(respira PRIVATE respira::sim respira::data_io respira::phantoms respira::registration
  respira::calibration CLI11::CLI11 nlohmann_json::nlohmann_json)
respira_warnings(respira)
install(TARGETS respira RUNTIME DESTINATION bin)
