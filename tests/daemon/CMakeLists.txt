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

# The held-RESET rule (motion/fault_reset.hpp), alone and with the state machine.
gantry_test(daemon_fault_reset_test fault_reset_test.cpp)
target_link_libraries(daemon_fault_reset_test PRIVATE gantryd_pure)

gantry_test(daemon_config_test config_test.cpp)
target_link_libraries(daemon_config_test PRIVATE gantryd_pure)
target_compile_definitions(daemon_config_test PRIVATE
  GANTRY_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/gantryd.toml")

gantry_test(daemon_bus_access_test bus_access_test.cpp)
target_link_libraries(daemon_bus_access_test PRIVATE gantryd_pure)

gantry_test(daemon_two_senders_test two_senders_test.cpp)
target_link_libraries(daemon_two_senders_test PRIVATE gantryd_pure)

gantry_test(daemon_job_caps_test job_caps_test.cpp)
target_link_libraries(daemon_job_caps_test PRIVATE gantryd_pure)

gantry_test(daemon_feed_rate_test feed_rate_test.cpp)
target_link_libraries(daemon_feed_rate_test PRIVATE gantryd_pure)

gantry_test(daemon_local_headroom_test local_headroom_test.cpp)
target_link_libraries(daemon_local_headroom_test PRIVATE gantryd_pure)

# systemd-analyze verify / security on systemd/gantryd.service. A missing systemd-analyze fails
# the test; exit 77 (skipped) only with GANTRY_NO_SYSTEMD=1, for machines that cannot have it.
set(gantryd_binary "")
if(TARGET gantryd)
  set(gantryd_binary $<TARGET_FILE:gantryd>)
endif()
add_test(NAME daemon_systemd_units
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_check.sh ${PROJECT_SOURCE_DIR}/systemd ${gantryd_binary})
set_tests_properties(daemon_systemd_units PROPERTIES LABELS unit SKIP_RETURN_CODE 77)

# docs/gantryd.dbc: grammar of its lines and agreement with every frame of docs/job-protocol.md.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME daemon_dbc
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_check.py
            ${PROJECT_SOURCE_DIR}/docs/gantryd.dbc ${PROJECT_SOURCE_DIR}/docs/job-protocol.md)
  set_tests_properties(daemon_dbc PROPERTIES LABELS unit)
endif()

# The one-line shell checksum of docs/job-protocol.md gives the COMMIT of its session.
add_test(NAME daemon_checksum_shell_line
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checksum_line_check.sh ${PROJECT_SOURCE_DIR}/docs/job-protocol.md)
set_tests_properties(daemon_checksum_shell_line PROPERTIES LABELS unit)

# docs/bad-input.md: every bad input tried on the code that refuses it (decoder, assembler, state
# machine, machine check, job file and configuration parsers, gantryd's start-up), rendered as a
# table and compared with the page; GANTRY_UPDATE_DOCS=1 rewrites the page's table. One file per
# area of rows (bad_input_rows.hpp).
gantry_test(daemon_bad_input_table_test bad_input_table_test.cpp bad_input_config.cpp
            bad_input_startup.cpp)
target_link_libraries(daemon_bad_input_table_test PRIVATE gantryd_pure gantryd_runtime
                      gantryctl_commands)
target_compile_definitions(daemon_bad_input_table_test PRIVATE
  GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GANTRY_GANTRYD="$<TARGET_FILE:gantryd>")
add_dependencies(daemon_bad_input_table_test gantryd)

gantry_test(daemon_trace_message_test trace_message_test.cpp)
target_link_libraries(daemon_trace_message_test PRIVATE gantryd_pure)

# Machines of 1 to 6 axes: configuration, decoder, assembler, encoder (docs/configuration.md).
gantry_test(daemon_axes_test axes_test.cpp)
target_link_libraries(daemon_axes_test PRIVATE gantryd_pure)
target_compile_definitions(daemon_axes_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(daemon_dual_drive_config_test dual_drive_config_test.cpp)
target_link_libraries(daemon_dual_drive_config_test PRIVATE gantryd_pure)
target_compile_definitions(daemon_dual_drive_config_test PRIVATE
  GANTRY_DUAL_EXAMPLE="${PROJECT_SOURCE_DIR}/examples/gantry-dual-x.toml")
