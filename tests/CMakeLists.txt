# Every test is a GoogleTest binary registered with ctest; each area owns its folder.
include(GoogleTest)

function(gantry_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock)
  gantry_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

# A test of the whole stack in one process, with a SCHED_FIFO RT loop and simulated drives
# (GANTRY_SOURCE_DIR for the demo configuration): two such tests at once on a 2-core machine
# starve each other's normal-priority planner thread, and a setpoint ring that runs dry ends the
# job (FAULT setpoint_underrun). The lock gantry_rt keeps them apart, and RUN_SERIAL keeps every
# other test off the machine meanwhile: under ASan with planning sweeps beside them, one simulated
# drive's record showed a target step of 1.4x the largest allowed while every setpoint the loop
# commanded was within the limits (most likely a target that reached the starved simulator after
# its SYNC; not yet confirmed), which the tests rightly count as a jump.
# usage: gantry_stack_test(name library...), the source is name.cpp.
function(gantry_stack_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gantry_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS unit RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)
endfunction()

# The counting operator new for allocation-free proofs (an object library: linking it replaces
# the global operator new of that test binary only).
add_library(gantry_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(gantry_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

# What tests and benchmarks share lives in tests/support, so that no test depends on bench code:
# the job sets (contour jobs, the moves of PEERS.md), the reader of docs/tasks' task files, and
# the searches the planner replaced (forward differences, coordinate descent; they use the
# planner's internal headers).
add_library(gantry_test_support INTERFACE)
target_include_directories(gantry_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(gantry_test_support INTERFACE gantry_core)
add_library(gantry_search_alternatives STATIC support/search_alternatives.cpp)
target_include_directories(gantry_search_alternatives PUBLIC ${PROJECT_SOURCE_DIR}/core/src)
target_link_libraries(gantry_search_alternatives PUBLIC gantry_test_support NLopt::nlopt)
gantry_warnings(gantry_search_alternatives)

# Every area, listed: a folder that goes missing fails the configuration instead of silently
# taking its tests away. tests/vcan last: the areas before it add to its single vcan run.
set(gantry_test_areas core core/planning drivers/can drivers/socketcan drivers/canopen sim
    daemon/protocol daemon/motion daemon/config daemon daemon/runtime daemon/gantryd daemon/gantryctl
    systemd bench fuzz package vcan)
foreach(area IN LISTS gantry_test_areas)
  add_subdirectory(${area})
endforeach()

# No test depends on bench code: a target outside tests/bench that includes that folder or links
# one of its targets fails the configuration (what both need goes to tests/support).
get_property(bench_targets DIRECTORY bench PROPERTY BUILDSYSTEM_TARGETS)
foreach(area IN LISTS gantry_test_areas)
  if(area STREQUAL "bench")
    continue()
  endif()
  get_property(area_targets DIRECTORY ${area} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(target IN LISTS area_targets)
    get_target_property(dirs ${target} INCLUDE_DIRECTORIES)
    get_target_property(links ${target} LINK_LIBRARIES)
    if(dirs MATCHES "tests/bench")
      message(FATAL_ERROR "tests/${area}: ${target} includes tests/bench; share through tests/support")
    endif()
    foreach(link IN LISTS links)
      if(link IN_LIST bench_targets)
        message(FATAL_ERROR "tests/${area}: ${target} links the bench target ${link}")
      endif()
    endforeach()
  endforeach()
endforeach()
