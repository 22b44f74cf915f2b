# gantryd_pure: the daemon's pure logic (job protocol, configuration, motion state machine,
# controlled stop). No sockets, threads or clocks, so all of it is tested in-process.
add_library(gantryd_pure STATIC
  ${CMAKE_CURRENT_LIST_DIR}/protocol/protocol_error.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/units.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/command.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/reply.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/reply_text.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/bus_access.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/control_message.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/job_caps.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/machine_envelope.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/job_encoder.cpp
  ${CMAKE_CURRENT_LIST_DIR}/protocol/job_assembler.cpp
  ${CMAKE_CURRENT_LIST_DIR}/motion/axis_group.cpp
  ${CMAKE_CURRENT_LIST_DIR}/motion/controlled_stop.cpp
  ${CMAKE_CURRENT_LIST_DIR}/config/config_file.cpp
  ${CMAKE_CURRENT_LIST_DIR}/config/bus_load.cpp
  ${CMAKE_CURRENT_LIST_DIR}/config/file_permissions.cpp
)
target_include_directories(gantryd_pure PUBLIC ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(gantryd_pure PUBLIC gantry_core gantry_drivers tomlplusplus::tomlplusplus)
gantry_warnings(gantryd_pure)
