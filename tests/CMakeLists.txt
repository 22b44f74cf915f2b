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

foreach(area core can drivers sim daemon runtime daemon_e2e cli vcan planning bench fuzz package)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
