# gantry_canopen: pure CANopen protocol logic (no I/O, no clock); it needs the medium's types only.
add_library(gantry_canopen STATIC
  axis_scale.cpp
  bus_budget.cpp
  cia402.cpp
  eds.cpp
  eds_check.cpp
  emcy.cpp
  event.cpp
  heartbeat_consumer.cpp
  heartbeat_producer.cpp
  homing.cpp
  master.cpp
  nmt.cpp
  node_boot.cpp
  pdo.cpp
  sdo_abort.cpp
  sdo_client.cpp
  sync.cpp
)
# libinih (Debian's libinih-dev) reads the INI form of an EDS (eds.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
target_include_directories(gantry_canopen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gantry_canopen PUBLIC gantry_can gantry_result PRIVATE PkgConfig::INIH)
gantry_warnings(gantry_canopen)
