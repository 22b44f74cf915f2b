gantry_test(cycle_loop_test cycle_loop_test.cpp)
target_link_libraries(cycle_loop_test PRIVATE gantryd_runtime gantry_alloc_counter)

gantry_test(fault_test fault_test.cpp)
target_link_libraries(fault_test PRIVATE gantryd_runtime)
target_compile_definitions(fault_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(log_limiter_test log_limiter_test.cpp)
target_link_libraries(log_limiter_test PRIVATE gantryd_runtime)
