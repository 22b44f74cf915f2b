# Tests of daemon/protocol: the job protocol's decoder, assembler and replies, bus access, the
# trace frames, and the documents that describe them (docs/job-protocol.md, docs/gantryd.dbc).

# The cansend session of docs/job-protocol.md, replayed through decoder, assembler and state
# machine: the document cannot drift from the code.
gantry_test(daemon_protocol_session_test protocol_session_test.cpp)
target_link_libraries(daemon_protocol_session_test PRIVATE gantryd_pure gantry_test_support)
target_compile_definitions(daemon_protocol_session_test PRIVATE
  GANTRY_JOB_PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/job-protocol.md")

gantry_test(daemon_protocol_test protocol_test.cpp)
target_link_libraries(daemon_protocol_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_bus_access_test bus_access_test.cpp)
target_link_libraries(daemon_bus_access_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_two_senders_test two_senders_test.cpp)
target_link_libraries(daemon_two_senders_test PRIVATE gantryd_pure gantry_test_support)

gantry_test(daemon_job_caps_test job_caps_test.cpp)
target_link_libraries(daemon_job_caps_test PRIVATE gantryd_pure gantry_test_support)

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

gantry_test(daemon_trace_message_test trace_message_test.cpp)
target_link_libraries(daemon_trace_message_test PRIVATE gantryd_pure gantry_test_support)
