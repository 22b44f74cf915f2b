# gantry_socketcan: the SocketCAN bus and the decoding of its error frames.
add_library(gantry_socketcan STATIC socketcan_bus.cpp error_frame.cpp)
target_link_libraries(gantry_socketcan PUBLIC gantry_can)
gantry_warnings(gantry_socketcan)
