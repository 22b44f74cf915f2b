gantry_test(cycle_loop_test cycle_loop_test.cpp)
target_link_libraries(cycle_loop_test PRIVATE gantryd_runtime gantry_alloc_counter)

# The whole stack in one process (gantry_stack_test: the RT lock, see tests/CMakeLists.txt).
gantry_stack_test(fault_test gantryd_runtime)

# Feed override, hold and resume on the same whole stack (and the same lock).
gantry_stack_test(feed_test gantryd_runtime)

# Drives that come up late, never, or vanish and return, on the same whole stack (and lock).
gantry_stack_test(late_drive_test gantryd_runtime)
# JOG end to end on the same whole stack (and the same lock): the loop runs the jog itself.
gantry_stack_test(jog_daemon_test gantryd_runtime)

gantry_test(log_limiter_test log_limiter_test.cpp)
target_link_libraries(log_limiter_test PRIVATE gantryd_runtime)

gantry_test(planner_memory_test planner_memory_test.cpp)
target_link_libraries(planner_memory_test PRIVATE gantryd_runtime gantry_alloc_counter)

gantry_test(control_socket_test control_socket_test.cpp)
target_link_libraries(control_socket_test PRIVATE gantryd_runtime gantryctl_commands)
target_compile_definitions(control_socket_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(streaming_test streaming_test.cpp)
target_link_libraries(streaming_test PRIVATE gantryd_runtime gantry_alloc_counter gantry_test_support)

# [[drives.<node>.sdo]] vendor writes from the configuration to the simulated drive (the whole
# stack in one process).
gantry_stack_test(vendor_write_test gantryd_runtime)

gantry_test(trace_store_test trace_store_test.cpp)
target_link_libraries(trace_store_test PRIVATE gantryd_runtime gantry_alloc_counter)

# gantryd in-process with its control socket: the trace fetched as gantryctl trace does.
gantry_stack_test(trace_fetch_test gantryd_runtime gantryctl_commands)

gantry_test(jog_test jog_test.cpp)
target_link_libraries(jog_test PRIVATE gantryd_runtime)

# Machines of 1, 2, 4 and 6 axes, the whole stack in one process.
gantry_stack_test(axes_run_test gantryd_runtime)
# Residual vibration of a bus job against the modes of the configuration, and gantryctl identify on
# the job trace, on the whole stack with a simulated structural mode.
gantry_stack_test(vibration_run_test gantryd_runtime gantryctl_commands)
# A dual-drive (gantry) x axis, the whole stack in one process.
gantry_stack_test(dual_drive_test gantryd_runtime)
# gantryctl identify --excite on the whole stack: its own move, the fit on its trace, the refusals.
gantry_stack_test(identify_excite_test gantryd_runtime gantryctl_commands)
