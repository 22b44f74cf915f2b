# Tests of daemon/motion: the axis group's state machine, the held RESET, the feed rate and the
# local headroom (pure, in-process).

gantry_test(daemon_axis_group_test axis_group_test.cpp)
target_link_libraries(daemon_axis_group_test PRIVATE gantryd_pure gantry_test_support)

# The held-RESET rule (motion/fault_reset.hpp), alone and with the state machine.
gantry_test(daemon_fault_reset_test fault_reset_test.cpp)
target_link_libraries(daemon_fault_reset_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_feed_rate_test feed_rate_test.cpp)
target_link_libraries(daemon_feed_rate_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_local_headroom_test local_headroom_test.cpp)
target_link_libraries(daemon_local_headroom_test PRIVATE gantryd_pure gantry_test_support)
