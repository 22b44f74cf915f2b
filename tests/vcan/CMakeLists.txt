# vcan integration tests: they need a kernel CAN stack and root on the interface, so they are not
# registered one by one (the host may have no CAN); run_vcan_tests.sh runs them all, natively or in
# user-mode Linux, and is the single ctest entry "vcan" (label vcan).

add_executable(socketcan_vcan_test socketcan_vcan_test.cpp)
target_link_libraries(socketcan_vcan_test PRIVATE gantry_socketcan gantry_alloc_counter GTest::gtest GTest::gtest_main)
gantry_warnings(socketcan_vcan_test)

# The CANopen master side of the end-to-end test (and its checker); gantry-sim plays the drives.
add_executable(gantry_e2e_master e2e_master.cpp)
target_link_libraries(gantry_e2e_master PRIVATE gantry_canopen gantry_socketcan)
gantry_warnings(gantry_e2e_master)

# One line per test: NAME<TAB>COMMAND, run by vcan_inner.sh with vcan0 up.
set(vcan_manifest_lines
    "socketcan_vcan_test\t$<TARGET_FILE:socketcan_vcan_test> --gtest_color=no"
    "candump_cansend\t${CMAKE_CURRENT_SOURCE_DIR}/candump_cansend_test.sh"
    "e2e_canopen\t${CMAKE_CURRENT_SOURCE_DIR}/e2e_canopen_test.sh $<TARGET_FILE:gantry_e2e_master> $<TARGET_FILE:gantry-sim> --interface vcan0 --nodes 1,2,3 --record-capacity 100000"
    "e2e_gantryd\t${CMAKE_CURRENT_SOURCE_DIR}/e2e_gantryd_test.sh $<TARGET_FILE:gantryd> $<TARGET_FILE:gantryctl> $<TARGET_FILE:gantry-sim> ${PROJECT_SOURCE_DIR}"
    "e2e_faults\t${CMAKE_CURRENT_SOURCE_DIR}/e2e_faults_test.sh $<TARGET_FILE:gantryd> $<TARGET_FILE:gantryctl> $<TARGET_FILE:gantry-sim> ${PROJECT_SOURCE_DIR}"
    "e2e_late_drive\t${CMAKE_CURRENT_SOURCE_DIR}/e2e_late_drive_test.sh $<TARGET_FILE:gantryd> $<TARGET_FILE:gantryctl> $<TARGET_FILE:gantry-sim> ${PROJECT_SOURCE_DIR}")
# Other areas can join this single UML boot instead of booting their own: before tests/vcan is
# processed (their folder comes first in tests/CMakeLists.txt) they append lines with
#   set_property(GLOBAL APPEND PROPERTY GANTRY_VCAN_TESTS "name\tcommand args")
get_property(vcan_extra_lines GLOBAL PROPERTY GANTRY_VCAN_TESTS)
list(APPEND vcan_manifest_lines ${vcan_extra_lines})
list(JOIN vcan_manifest_lines "\n" vcan_manifest)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/vcan_tests.txt CONTENT "${vcan_manifest}\n")

add_custom_target(vcan_tests DEPENDS socketcan_vcan_test gantry_e2e_master gantry-sim gantryd gantryctl)

# One UML boot for every test; the process-level fault test alone takes 1-2 minutes of it on a
# loaded machine, so the run gets 500 s (the harness's default is 300), within ctest's 600.
add_test(NAME vcan
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_tests.sh
                 --manifest ${CMAKE_CURRENT_BINARY_DIR}/vcan_tests.txt
                 --work ${CMAKE_CURRENT_BINARY_DIR}/vcan-run --timeout 500)
set_tests_properties(vcan PROPERTIES LABELS vcan TIMEOUT 600 RUN_SERIAL TRUE)
