# Rest-to-rest point-to-point moves from the closed-form S-curve (s_curve.hpp,
# point_to_point.hpp), and the dispatch between them and the search (plan_time_optimal):
# included from core/CMakeLists.txt after planning.cmake.
target_sources(gantry_core PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/src/s_curve.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/point_to_point.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/plan_time_optimal.cpp
)
