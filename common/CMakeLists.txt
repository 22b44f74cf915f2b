# gantry_result: the error vocabulary every layer shares (Status, Result<T>, ErrorCode). Header-only
# and in a folder of its own, so that the drivers use it without linking core (and without seeing
# core's headers), and core, the daemon and the simulator use the same one.
add_library(gantry_result INTERFACE)
target_include_directories(gantry_result INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
