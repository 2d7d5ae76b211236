# sim: the discrete model and its step. Eigen (and std::thread for the
# per-element loops' pool, internal/thread_pool.h) only: no file I/O, no
# PCL/CGAL/OpenCV, no OpenMP. Templated on the scalar type so that ceres::Jet
# flows through a whole simulation; double is instantiated here.
file(GLOB _sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(sim SOURCES ${_sim_sources} PUBLIC_DEPS Eigen3::Eigen Threads::Threads)
