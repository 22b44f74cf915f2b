# The time-optimal timing (planner.hpp, timing.hpp): included from core/CMakeLists.txt.
target_sources(gantry_core PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/timing.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/planner.cpp
)
target_link_libraries(gantry_core PRIVATE NLopt::nlopt)
