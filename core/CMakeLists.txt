# gantry_core: pure computation (no I/O, no clocks, no threads).
add_library(gantry_core STATIC
  src/result.cpp
  src/method.cpp
  src/polynomial.cpp
  src/trajectory.cpp
  src/extrema.cpp
  src/metrics.cpp
  src/sampling.cpp
  src/interpolation.cpp
  src/csv.cpp
  src/job_file.cpp
)
target_include_directories(gantry_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_core PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus PRIVATE ${LAPACK_LIBRARIES})
gantry_warnings(gantry_core)
include(${CMAKE_CURRENT_SOURCE_DIR}/planning.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/point_to_point.cmake)
