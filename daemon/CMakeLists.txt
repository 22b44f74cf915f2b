# gantryd_pure: the daemon's pure logic (job protocol, configuration, motion state machine,
# controlled stop). No sockets, threads or clocks, so all of it is tested in-process.
add_library(gantryd_pure STATIC
  protocol/protocol_error.cpp
  protocol/units.cpp
  protocol/command.cpp
  protocol/reply.cpp
  protocol/reply_text.cpp
  protocol/bus_access.cpp
  protocol/control_message.cpp
  protocol/trace_message.cpp
  protocol/job_caps.cpp
  protocol/machine_envelope.cpp
  protocol/job_encoder.cpp
  protocol/job_assembler.cpp
  motion/axis_group.cpp
  motion/fault_reset.cpp
  motion/jog.cpp
  motion/feed_rate.cpp
  motion/local_headroom.cpp
  config/config_file.cpp
  config/bus_load.cpp
  config/file_permissions.cpp
  config/drive_setup.cpp
  config/drive_eds.cpp
)
target_include_directories(gantryd_pure PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/protocol/include
                           ${CMAKE_CURRENT_SOURCE_DIR}/motion/include ${CMAKE_CURRENT_SOURCE_DIR}/config/include)
target_link_libraries(gantryd_pure PUBLIC gantry_core gantry_canopen tomlplusplus::tomlplusplus)
gantry_warnings(gantryd_pure)

# gantryctl (the command-line client) and gantryd (the daemon).
add_subdirectory(gantryctl)

# gantryd_runtime: the threads, the ring and the RT loop (daemon/runtime).
add_library(gantryd_runtime STATIC
  runtime/cycle_loop.cpp
  runtime/rt_thread.cpp
  runtime/streamer.cpp
  runtime/embedded_sim.cpp
  runtime/controller.cpp
  runtime/log_limiter.cpp
  runtime/control_socket.cpp
  runtime/trace_store.cpp
  runtime/system.cpp
)
target_include_directories(gantryd_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/runtime/include)
target_link_libraries(gantryd_runtime PUBLIC gantry_core gantry_canopen gantry_socketcan gantry_unix_socket
                      gantry_sim gantryd_pure spdlog::spdlog Boost::headers Threads::Threads)
gantry_warnings(gantryd_runtime)

# gantryd, the daemon.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_executable(gantryd gantryd/main.cpp gantryd/app.cpp)
target_link_libraries(gantryd PRIVATE gantryd_runtime PkgConfig::SYSTEMD)
# Symbols bound at start-up: the first job's planning and the RT loop's first cycles do not pay
# for lazy binding (docs/planning.md, "Planning time where the user meets it").
target_link_options(gantryd PRIVATE -Wl,-z,now)
gantry_warnings(gantryd)
install(TARGETS gantryd RUNTIME DESTINATION bin)
