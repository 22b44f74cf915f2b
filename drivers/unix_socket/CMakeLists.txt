#sources of gantry_drivers for unix_socket / : a Unix socket file owned for a process's lifetime.
target_sources(gantry_drivers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} / socket_file.cpp)
