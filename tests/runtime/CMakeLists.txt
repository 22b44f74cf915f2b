gantry_test(cycle_loop_test cycle_loop_test.cpp)
target_link_libraries(cycle_loop_test PRIVATE gantryd_runtime gantry_alloc_counter)

# The whole stack in one process, with a SCHED_FIFO RT loop and simulated drives: two such tests at
# once on a 2-core machine starve each other's normal-priority planner thread, and a setpoint
# ring that runs dry ends the job (FAULT setpoint_underrun). The lock gantry_rt keeps them apart,
# and RUN_SERIAL keeps every other test off the machine meanwhile: under ASan with planning sweeps
# beside them, one simulated drive's record showed a target step of 1.4x the largest allowed while
# every setpoint the loop commanded was within the limits (most likely a target that reached the
# starved simulator after its SYNC; not yet confirmed), which the tests rightly count as a jump.
add_executable(fault_test fault_test.cpp)
target_link_libraries(fault_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(fault_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(fault_test)
gtest_discover_tests(fault_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# Feed override, hold and resume on the same whole stack (and the same lock).
add_executable(feed_test feed_test.cpp)
target_link_libraries(feed_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(feed_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(feed_test)
gtest_discover_tests(feed_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# Drives that come up late, never, or vanish and return, on the same whole stack (and lock).
add_executable(late_drive_test late_drive_test.cpp)
target_link_libraries(late_drive_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(late_drive_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(late_drive_test)
gtest_discover_tests(late_drive_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)
# JOG end to end on the same whole stack (and the same lock): the loop runs the jog itself.
add_executable(jog_daemon_test jog_daemon_test.cpp)
target_link_libraries(jog_daemon_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(jog_daemon_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(jog_daemon_test)
gtest_discover_tests(jog_daemon_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

gantry_test(log_limiter_test log_limiter_test.cpp)
target_link_libraries(log_limiter_test PRIVATE gantryd_runtime)

gantry_test(planner_memory_test planner_memory_test.cpp)
target_link_libraries(planner_memory_test PRIVATE gantryd_runtime gantry_alloc_counter)

gantry_test(control_socket_test control_socket_test.cpp)
target_link_libraries(control_socket_test PRIVATE gantryd_runtime gantryctl_commands)
target_compile_definitions(control_socket_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(streaming_test streaming_test.cpp)
target_link_libraries(streaming_test PRIVATE gantryd_runtime gantry_alloc_counter)
target_include_directories(streaming_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/bench)

# [[drives.<node>.sdo]] vendor writes from the configuration to the simulated drive (the whole
# stack in one process: the RT lock like fault_test).
add_executable(vendor_write_test vendor_write_test.cpp)
target_link_libraries(vendor_write_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main)
target_compile_definitions(vendor_write_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(vendor_write_test)
gtest_discover_tests(vendor_write_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

gantry_test(trace_store_test trace_store_test.cpp)
target_link_libraries(trace_store_test PRIVATE gantryd_runtime gantry_alloc_counter)

# gantryd in-process with its control socket: the trace fetched as gantryctl trace does. The
# whole stack with a SCHED_FIFO loop, as fault_test: kept apart from it by the same lock.
add_executable(trace_fetch_test trace_fetch_test.cpp)
target_link_libraries(trace_fetch_test PRIVATE gantryd_runtime gantryctl_commands GTest::gtest
                      GTest::gtest_main GTest::gmock)
target_compile_definitions(trace_fetch_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(trace_fetch_test)
gtest_discover_tests(trace_fetch_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

gantry_test(jog_test jog_test.cpp)
target_link_libraries(jog_test PRIVATE gantryd_runtime)

# Machines of 1, 2, 4 and 6 axes, the whole stack in one process (RT lock as fault_test).
add_executable(axes_run_test axes_run_test.cpp)
target_link_libraries(axes_run_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(axes_run_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(axes_run_test)
gtest_discover_tests(axes_run_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# Residual vibration of a bus job against the modes of the configuration, and gantryctl identify on
# the job trace, on the whole stack with a simulated structural mode (RT lock as fault_test).
add_executable(vibration_run_test vibration_run_test.cpp)
target_link_libraries(vibration_run_test PRIVATE gantryd_runtime gantryctl_commands GTest::gtest
                      GTest::gtest_main GTest::gmock)
target_compile_definitions(vibration_run_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(vibration_run_test)
gtest_discover_tests(vibration_run_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)
# A dual-drive (gantry) x axis, the whole stack in one process (RT lock as fault_test).
add_executable(dual_drive_test dual_drive_test.cpp)
target_link_libraries(dual_drive_test PRIVATE gantryd_runtime GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(dual_drive_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gantry_warnings(dual_drive_test)
gtest_discover_tests(dual_drive_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)
