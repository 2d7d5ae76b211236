# The respira command line. One file per sub-command in commands/ (the phantoms: commands/phantom/).
# Pieces shared by the commands (exit codes, interrupts) are apps/*.cpp.
file(GLOB _shared CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB_RECURSE _cmds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(respira ${_shared} ${_cmds})
target_include_directories(respira PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(respira PRIVATE respira::sim respira::data_io respira::phantoms respira::registration
  respira::calibration respira::report respira::pipeline CLI11::CLI11 nlohmann_json::nlohmann_json)
respira_warnings(respira)
install(TARGETS respira RUNTIME DESTINATION bin)

# The version and git commit for `respira --version`, fixed at configure time
# ("unknown" outside a git checkout). Re-run cmake to refresh the commit.
find_package(Git QUIET)
set(RESPIRA_GIT_COMMIT "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} -C ${PROJECT_SOURCE_DIR} describe --always --dirty --abbrev=12
    OUTPUT_VARIABLE _describe OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _describe_rc ERROR_QUIET)
  if(_describe_rc EQUAL 0 AND _describe)
    set(RESPIRA_GIT_COMMIT "${_describe}")
  endif()
endif()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.h @ONLY)
target_include_directories(respira PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
