# gantry_core: pure computation (no I/O, no clocks; threads only in ThreadPool, which callers
# create and pass in: core's computations never start one themselves).
add_library(gantry_core STATIC
  src/result.cpp
  src/method.cpp
  src/polynomial.cpp
  src/trajectory.cpp
  src/extrema.cpp
  src/metrics.cpp
  # The point-to-point construction right after what it calls (extrema, metrics): a cold
  # process then faults in fewer pages of code to plan a move (docs/planning.md).
  src/s_curve.cpp
  src/point_to_point.cpp
  src/plan_time_optimal.cpp
  src/sampling.cpp
  src/band_lu.cpp
  src/interpolation.cpp
  src/csv.cpp
  src/job_file.cpp
  src/thread_pool.cpp
)
target_include_directories(gantry_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_core PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus Threads::Threads)
gantry_warnings(gantry_core)
include(${CMAKE_CURRENT_SOURCE_DIR}/planning.cmake OPTIONAL)
