# Tests of the daemon's pure logic (daemon/protocol, daemon/config, daemon/motion) and of the
# systemd files.

# The cansend session of docs/job-protocol.md, replayed through decoder, assembler and state
# machine: the document cannot drift from the code.
gantry_test(daemon_protocol_session_test protocol_session_test.cpp)
target_link_libraries(daemon_protocol_session_test PRIVATE gantryd_pure)
target_compile_definitions(daemon_protocol_session_test PRIVATE
  GANTRY_JOB_PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/job-protocol.md")

gantry_test(daemon_protocol_test protocol_test.cpp)
target_link_libraries(daemon_protocol_test PRIVATE gantryd_pure)

gantry_test(daemon_axis_group_test axis_group_test.cpp)
target_link_libraries(daemon_axis_group_test PRIVATE gantryd_pure)

gantry_test(daemon_config_test config_test.cpp)
target_link_libraries(daemon_config_test PRIVATE gantryd_pure)
target_compile_definitions(daemon_config_test PRIVATE
  GANTRY_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/gantryd.toml")

gantry_test(daemon_controlled_stop_test controlled_stop_test.cpp)
target_link_libraries(daemon_controlled_stop_test PRIVATE gantryd_pure)
