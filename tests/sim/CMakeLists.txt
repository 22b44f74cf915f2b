# gantry_sim: in-process tests with an injected clock and hand-written frames.
gantry_test(sim_tests
  ${CMAKE_CURRENT_SOURCE_DIR}/sim_test_util.hpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sdo_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/nmt_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/nmt_slave_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pdo_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pdo_part_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cia402_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cia402_state_machine_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cia402_device_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/supervision_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fault_injection_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/axis_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/record_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/homing_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/power_schedule_test.cpp)
target_link_libraries(sim_tests PRIVATE gantry_sim)

# The program's command line (runs the binary; needs no CAN interface).
gantry_test(sim_program_test ${CMAKE_CURRENT_SOURCE_DIR}/program_test.cpp)
target_compile_definitions(sim_program_test PRIVATE GANTRY_SIM_BIN="$<TARGET_FILE:gantry-sim>"
                           GANTRY_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
add_dependencies(sim_program_test gantry-sim)

# gantry-sim on vcan0 (cansend/candump/control socket/SIGTERM), through the vcan harness of
# tests/vcan (natively or in user-mode Linux); label vcan like the other kernel CAN tests.
# It joins the single vcan run of tests/vcan (one user-mode Linux boot for all vcan tests).
set_property(GLOBAL APPEND PROPERTY GANTRY_VCAN_TESTS
             "sim_vcan\t${CMAKE_CURRENT_SOURCE_DIR}/sim_vcan_test.sh $<TARGET_FILE:gantry-sim>")

# The program's control socket (a Unix datagram socket in a scratch folder).
gantry_test(sim_control_socket_test ${CMAKE_CURRENT_SOURCE_DIR}/control_socket_test.cpp)
target_link_libraries(sim_control_socket_test PRIVATE gantry_sim_control)

# The boot of the master held against the EDS gantry-sim writes (examples/gantry-sim.eds).
gantry_test(sim_eds_check_test ${CMAKE_CURRENT_SOURCE_DIR}/eds_check_test.cpp)
target_link_libraries(sim_eds_check_test PRIVATE gantry_sim)
target_compile_definitions(sim_eds_check_test PRIVATE GANTRY_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
