# Graded examples, each a short main.cpp using the public API.
add_executable(example_01_simulate_sphere 01_simulate_sphere/main.cpp)
target_link_libraries(example_01_simulate_sphere PRIVATE respira::sim)
add_executable(example_02_diaphragm_from_mri 02_diaphragm_from_mri/main.cpp)
target_link_libraries(example_02_diaphragm_from_mri PRIVATE respira::data_io)
foreach(_e example_01_simulate_sphere example_02_diaphragm_from_mri)
  respira_warnings(${_e})
endforeach()
