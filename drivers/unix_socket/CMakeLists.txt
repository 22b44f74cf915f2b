# gantry_unix_socket: a Unix socket file owned for a process's lifetime (the control sockets).
add_library(gantry_unix_socket STATIC socket_file.cpp)
target_include_directories(gantry_unix_socket PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
gantry_warnings(gantry_unix_socket)
