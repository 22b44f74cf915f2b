# The drivers, one library per layer, so that the link line says what may use what:
#   gantry_can          the CAN medium: frames, the Bus interface, frame sinks, the in-process bus
#   gantry_socketcan    SocketCAN (Linux sockets); links gantry_can
#   gantry_canopen      pure CANopen protocol logic (no I/O, no clock); links gantry_can only
#   gantry_unix_socket  the Unix socket files of the local control sockets
# Each library has its own include folder, <part>/include/gantry/<part>/, so a header is included
# as "gantry/can/...", "gantry/canopen/...", and a library sees only the headers of what it links.
add_subdirectory(can)
add_subdirectory(socketcan)
add_subdirectory(canopen)
add_subdirectory(unix_socket)
