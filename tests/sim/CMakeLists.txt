# gantry_sim: in-process tests with an injected clock and hand-written frames.
gantry_test(sim_tests
  ${CMAKE_CURRENT_SOURCE_DIR}/sim_test_util.hpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sdo_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/nmt_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pdo_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cia402_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/supervision_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fault_injection_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/axis_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/record_test.cpp)
target_link_libraries(sim_tests PRIVATE gantry_sim)
