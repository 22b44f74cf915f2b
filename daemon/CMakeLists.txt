include(${CMAKE_CURRENT_SOURCE_DIR}/pure.cmake)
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
  runtime/system.cpp
)
target_include_directories(gantryd_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gantryd_runtime PUBLIC gantry_core gantry_drivers gantry_sim gantryd_pure spdlog::spdlog Threads::Threads)
gantry_warnings(gantryd_runtime)

# gantryd, the daemon.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
add_executable(gantryd gantryd/main.cpp gantryd/app.cpp)
target_link_libraries(gantryd PRIVATE gantryd_runtime PkgConfig::SYSTEMD)
gantry_warnings(gantryd)
install(TARGETS gantryd RUNTIME DESTINATION bin)
