# Host-side unit tests of drivers/can: the in-process bus and its filters.
gantry_test(can_inprocess_bus_test inprocess_bus_test.cpp)
target_link_libraries(can_inprocess_bus_test PRIVATE gantry_can gantry_alloc_counter)
