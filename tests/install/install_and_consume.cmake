# cmake -P script run by ctest (tests/install/CMakeLists.txt):
#  1. cmake --install the build into WORK_DIR/prefix;
#  2. the exported package must not carry the build machine's -march, and
#     respira::sim's interface must not name VTK or Ceres;
#  3. configure the consumer with VTK and Ceres hidden
#     (CMAKE_DISABLE_FIND_PACKAGE_*), build it, check that no -march reached
#     its compile commands, and run it (it checks its own numbers).
foreach(v RESPIRA_BINARY_DIR CONSUMER_SOURCE_DIR WORK_DIR GENERATOR CXX_COMPILER)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "install_and_consume: ${v} is not set")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install_and_consume: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

run("cmake --install" ${CMAKE_COMMAND} --install ${RESPIRA_BINARY_DIR} --prefix ${prefix})
foreach(f include/respira/sim/builder.h include/respira/data_io/scene.h include/respira/phantoms/trunk.h
          lib/cmake/respira/respiraConfig.cmake lib/cmake/respira/respiraTargets.cmake)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install_and_consume: ${f} was not installed")
  endif()
endforeach()

file(GLOB package_files ${prefix}/lib/cmake/respira/*.cmake)
foreach(f ${package_files})
  file(READ ${f} text)
  if(text MATCHES "-march")
    message(FATAL_ERROR "install_and_consume: ${f} forces -march on consumers")
  endif()
endforeach()
file(READ ${prefix}/lib/cmake/respira/respiraTargets.cmake targets)
string(REGEX MATCH "set_target_properties\\(respira::sim PROPERTIES[^)]*\\)" sim_props "${targets}")
if(NOT sim_props)
  message(FATAL_ERROR "install_and_consume: respira::sim is not in respiraTargets.cmake")
endif()
if(sim_props MATCHES "VTK|Ceres|ceres")
  message(FATAL_ERROR "install_and_consume: respira::sim's interface needs VTK or Ceres:\n${sim_props}")
endif()

run("configuring the consumer" ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON -DCMAKE_DISABLE_FIND_PACKAGE_VTK=ON -DCMAKE_DISABLE_FIND_PACKAGE_Ceres=ON)
run("building the consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
file(READ ${WORK_DIR}/build/compile_commands.json commands)
if(commands MATCHES "-march")
  message(FATAL_ERROR "install_and_consume: -march reached the consumer:\n${commands}")
endif()
run("running the consumer" ${WORK_DIR}/build/consumer)
if(NOT last_output MATCHES "respira consumer: ok")
  message(FATAL_ERROR "install_and_consume: unexpected consumer output:\n${last_output}")
endif()
message(STATUS "${last_output}")
file(REMOVE_RECURSE ${WORK_DIR})
