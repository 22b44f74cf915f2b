# Every test is a GoogleTest binary registered with ctest; each area owns its folder.
include(GoogleTest)

function(gantry_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock)
  gantry_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

# The counting operator new for allocation-free proofs (an object library: linking it replaces
# the global operator new of that test binary only).
add_library(gantry_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(gantry_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

# Every area, listed: a folder that goes missing fails the configuration instead of silently
# taking its tests away. tests/vcan last: the areas before it add to its single vcan run.
add_subdirectory(core)
add_subdirectory(planning)
add_subdirectory(can)
add_subdirectory(socketcan)
add_subdirectory(canopen)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(runtime)
add_subdirectory(daemon_e2e)
add_subdirectory(cli)
add_subdirectory(bench)
add_subdirectory(fuzz)
add_subdirectory(package)
add_subdirectory(vcan)
