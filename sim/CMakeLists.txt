# sim: the discrete model and its step. Eigen (and std::thread for the
# per-element loops' pool, internal/thread_pool.h) only: no file I/O, no
# PCL/CGAL/OpenCV. Templated on the scalar type so that ceres::Jet flows
# through a whole simulation; double is instantiated here.
# OpenMP: no loop is shared out by it any more (the pool does that), but the
# loops that were OpenMP regions still run each chunk in a region of one
# thread (internal::RunRangeOutlined): GCC fuses multiply-adds per function,
# and only so compiled is the double step bitwise what it was (layer
# placement moved by 1 ulp otherwise).
file(GLOB _sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
respira_module(sim SOURCES ${_sim_sources} PUBLIC_DEPS Eigen3::Eigen Threads::Threads OpenMP::OpenMP_CXX)
