# gantry_core: pure computation (no I/O, no clocks; threads only in ThreadPool, which callers
# create and pass in: core's computations never start one themselves).
add_library(gantry_core STATIC
  # Callers before callees, the point-to-point construction first: the linker takes an
  # archive's members in this order in one pass, so the code a point-to-point plan runs lies
  # together and a cold process faults in fewer pages of it (docs/planning.md).
  src/plan_time_optimal.cpp
  src/point_to_point.cpp
  src/s_curve.cpp
  src/controlled_stop.cpp
  src/extrema.cpp
  src/metrics.cpp
  src/trajectory.cpp
  src/polynomial.cpp
  src/method.cpp
  src/sampling.cpp
  src/cycle_walk.cpp
  src/band_lu.cpp
  src/interpolation.cpp
  src/csv.cpp
  src/job_file.cpp
  src/thread_pool.cpp
  src/vibration.cpp
)
target_include_directories(gantry_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_core PUBLIC gantry_result Eigen3::Eigen tomlplusplus::tomlplusplus Threads::Threads)
gantry_warnings(gantry_core)
# The time-optimal timing (planner.hpp, timing.hpp).
# src/planner.cpp is the entry point; src/planning/ holds its parts (request validation, the
# search phases, the job-level orchestration, cyclic jobs).
target_sources(gantry_core PRIVATE
  src/timing.cpp
  src/planner.cpp
  src/planning/request.cpp
  src/planning/limits.cpp
  src/planning/virtual_points.cpp
  src/planning/optimiser.cpp
  src/planning/equalise.cpp
  src/planning/smoothed_search.cpp
  src/planning/slsqp.cpp
  src/planning/feasible_shift.cpp
  src/planning/plan_job.cpp
  src/planning/cyclic.cpp
  src/planning/windowed_problem.cpp
  src/planning/windowed.cpp
  src/planning/chunked_estimate.cpp
  src/planning/lookahead_estimate.cpp
  src/planning/one_cycle.cpp
  src/planning/suppress_modes.cpp
  src/planning/residual_constraints.cpp
)
target_link_libraries(gantry_core PRIVATE NLopt::nlopt)
