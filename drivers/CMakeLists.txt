# gantry_drivers: the CAN medium (can/, socketcan/), the CANopen protocol logic (canopen/) and the
# Unix socket files of the local control sockets (unix_socket/).
add_library(gantry_drivers STATIC can/frame_text.cpp)
target_include_directories(gantry_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gantry_drivers PUBLIC Threads::Threads)
gantry_warnings(gantry_drivers)
add_subdirectory(can)
add_subdirectory(socketcan)
add_subdirectory(unix_socket)
add_subdirectory(canopen)
