# Tests of drivers/canopen: in-process, injected clock, scripted fake drives (fake_drive.hpp).
gantry_test(canopen_test
  nmt_sync_test.cpp
  sdo_client_test.cpp
  pdo_test.cpp
  heartbeat_emcy_test.cpp
  cia402_test.cpp
  node_boot_test.cpp
  master_test.cpp
  late_drive_test.cpp
  homing_test.cpp
  axis_scale_test.cpp
  bus_budget_test.cpp
  eds_test.cpp
)
target_link_libraries(canopen_test PRIVATE gantry_canopen)

# Own binary: it replaces the global operator new/delete to count allocations.
gantry_test(canopen_no_alloc_test no_alloc_test.cpp)
target_link_libraries(canopen_no_alloc_test PRIVATE gantry_alloc_counter)
target_link_libraries(canopen_no_alloc_test PRIVATE gantry_canopen)
