# Host-side unit tests of the CAN media: the in-process bus, filters, error-frame decoding.
gantry_test(can_inprocess_bus_test inprocess_bus_test.cpp)
target_link_libraries(can_inprocess_bus_test PRIVATE gantry_can gantry_alloc_counter)
gantry_test(can_socketcan_host_test socketcan_host_test.cpp)
target_link_libraries(can_socketcan_host_test PRIVATE gantry_socketcan)
