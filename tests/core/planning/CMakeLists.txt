gantry_test(planning_test planner_test.cpp)
# The task files of docs/tasks and their reader (tests/support, shared with the benchmarks).
target_link_libraries(planning_test PRIVATE gantry_core gantry_search_alternatives)
target_include_directories(planning_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(planning_test PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")

gantry_test(timing_gradient_test timing_gradient_test.cpp)
target_link_libraries(timing_gradient_test PRIVATE gantry_core NLopt::nlopt)
target_include_directories(timing_gradient_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

gantry_test(windowed_test windowed_test.cpp)
target_link_libraries(windowed_test PRIVATE gantry_core gantry_test_support NLopt::nlopt)
target_include_directories(windowed_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

gantry_test(s_curve_test s_curve_test.cpp)
target_link_libraries(s_curve_test PRIVATE gantry_core gantry_test_support)
gantry_test(point_to_point_test point_to_point_test.cpp)
# The moves of PEERS.md (tests/support/peers_moves.hpp), shared with the benchmarks.
target_link_libraries(point_to_point_test PRIVATE gantry_core gantry_test_support)
gantry_test(vibration_test vibration_test.cpp)
target_link_libraries(vibration_test PRIVATE gantry_core gantry_test_support)
target_compile_definitions(vibration_test PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")

gantry_test(plan_memory_test plan_memory_test.cpp)
target_link_libraries(plan_memory_test PRIVATE gantry_core gantry_test_support)

gantry_test(cyclic_plan_test cyclic_plan_test.cpp)
target_link_libraries(cyclic_plan_test PRIVATE gantry_core gantry_search_alternatives)
target_compile_definitions(cyclic_plan_test PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")
