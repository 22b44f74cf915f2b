# sources of gantry_drivers for canopen/: pure CANopen protocol logic (no I/O, no clock).
target_sources(gantry_drivers PRIVATE
  axis_scale.cpp
  bus_budget.cpp
  cia402.cpp
  emcy.cpp
  event.cpp
  heartbeat_consumer.cpp
  heartbeat_producer.cpp
  master.cpp
  nmt.cpp
  node_boot.cpp
  pdo.cpp
  sdo_abort.cpp
  sdo_client.cpp
  sync.cpp
)
