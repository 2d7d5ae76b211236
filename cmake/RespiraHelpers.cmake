# Warnings are errors-in-spirit: the tree is kept -Wall -Wextra clean.
function(respira_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

# respira_module(NAME [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# One library per module: folder NAME/, target respira_NAME, alias respira::NAME,
# headers under NAME/include/respira/NAME/. Sources are NAME/src/*.cpp.
function(respira_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(ARG_SOURCES)
    add_library(respira_${name} STATIC ${ARG_SOURCES})
    target_include_directories(respira_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:include>)
    target_link_libraries(respira_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    respira_warnings(respira_${name})
  else()
    add_library(respira_${name} INTERFACE)
    target_include_directories(respira_${name} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:include>)
    target_link_libraries(respira_${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  set_target_properties(respira_${name} PROPERTIES EXPORT_NAME ${name})
  add_library(respira::${name} ALIAS respira_${name})
  set_property(GLOBAL APPEND PROPERTY RESPIRA_EXPORTED_TARGETS respira_${name})
endfunction()
