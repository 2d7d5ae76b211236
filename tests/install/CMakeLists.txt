# Installs the build into a temporary prefix and builds a tiny consumer with
# find_package(respira COMPONENTS sim) and respira::sim (issue 8 item 10). It
# installs what the default target builds, so run it after `cmake --build`
# of everything (ctest -R install_and_consume).
add_test(NAME install_and_consume
  COMMAND ${CMAKE_COMMAND}
    -DRESPIRA_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_and_consume
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_and_consume.cmake)
set_tests_properties(install_and_consume PROPERTIES TIMEOUT 300)
