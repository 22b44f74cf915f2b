# gantry_sim (library) and gantry-sim (program): simulated CiA 402 drives.
# The library is pure logic (frames and a time value in, frames out); the program owns the
# SocketCAN bus, the monotonic clock and the control channel.
add_library(gantry_sim STATIC
  src/axis_model.cpp
  src/object_dictionary.cpp
  src/sdo_server.cpp
  src/nmt_slave.cpp
  src/pdo.cpp
  src/cia402_state_machine.cpp
  src/cia402_device.cpp
  src/drive.cpp
  src/homing.cpp
  src/network.cpp
  src/power_schedule.cpp
  src/setpoint_record.cpp
  src/eds_export.cpp)
target_include_directories(gantry_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The drives speak CANopen over the medium's types: no SocketCAN here (the program has it).
target_link_libraries(gantry_sim PUBLIC gantry_canopen)
gantry_warnings(gantry_sim)

# The program's control socket (I/O, kept out of the pure library; tested in tests/sim).
add_library(gantry_sim_control STATIC src/control_socket.cpp)
target_include_directories(gantry_sim_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(gantry_sim_control PUBLIC gantry_unix_socket gantry_result)
gantry_warnings(gantry_sim_control)

add_executable(gantry-sim src/main.cpp)
target_link_libraries(gantry-sim PRIVATE gantry_sim gantry_sim_control gantry_socketcan)
gantry_warnings(gantry-sim)
install(TARGETS gantry-sim RUNTIME DESTINATION bin)
