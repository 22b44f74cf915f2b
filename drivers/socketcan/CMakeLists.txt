# sources of gantry_drivers for socketcan/: the SocketCAN bus and error-frame decoding.
target_sources(gantry_drivers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/socketcan_bus.cpp
                                      ${CMAKE_CURRENT_SOURCE_DIR}/error_frame.cpp)
