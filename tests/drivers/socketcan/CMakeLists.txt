# Host-side unit tests of drivers/socketcan that need no CAN interface (error-frame decoding, the
# refusals of open()); the kernel's vcan is exercised in tests/vcan.
gantry_test(can_socketcan_host_test socketcan_host_test.cpp)
target_link_libraries(can_socketcan_host_test PRIVATE gantry_socketcan)
