# gantry_socketcan: the SocketCAN bus and the decoding of its error frames.
add_library(gantry_socketcan STATIC socketcan_bus.cpp error_frame.cpp)
target_include_directories(gantry_socketcan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_socketcan PUBLIC gantry_can gantry_result)
gantry_warnings(gantry_socketcan)
