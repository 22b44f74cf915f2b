# Tests of daemon/motion: the axis group's state machine, the controlled stop, the feed rate and the
# local headroom (pure, in-process).

gantry_test(daemon_axis_group_test axis_group_test.cpp)
target_link_libraries(daemon_axis_group_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_controlled_stop_test controlled_stop_test.cpp)
target_link_libraries(daemon_controlled_stop_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_feed_rate_test feed_rate_test.cpp)
target_link_libraries(daemon_feed_rate_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_local_headroom_test local_headroom_test.cpp)
target_link_libraries(daemon_local_headroom_test PRIVATE gantryd_pure gantry_test_support)
