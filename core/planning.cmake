# The time-optimal timing (planner.hpp, timing.hpp): included from core/CMakeLists.txt.
# src/planner.cpp is the entry point; src/planning/ holds its parts (request validation, the
# search phases, the job-level orchestration, cyclic jobs).
target_sources(gantry_core PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/timing.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/request.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/limits.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/virtual_points.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/optimiser.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/equalise.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/smoothed_search.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/slsqp.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/feasible_shift.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/plan_job.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/cyclic.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/windowed_problem.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/windowed.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/one_cycle.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planning/suppress_modes.cpp
)
target_link_libraries(gantry_core PRIVATE NLopt::nlopt)
