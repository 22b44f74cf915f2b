cmake_minimum_required(VERSION 3.25)
project(gantryd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(GANTRY_SANITIZE_ADDRESS "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(GANTRY_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(GANTRY_BENCHMARKS "Build the benchmarks (Google Benchmark and bench binaries)" ON)
option(GANTRY_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
option(GANTRY_TESTS "Build the tests" ON)

include(cmake/Warnings.cmake)
include(cmake/Sanitizers.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(LAPACK REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
# Header-only: boost::lockfree for the RT loop's queues (daemon/runtime).
find_package(Boost 1.74 REQUIRED)

add_subdirectory(common)
add_subdirectory(core)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(daemon)

if(GANTRY_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# Install rules and the Debian package (cpack in the build folder): cmake/Package.cmake.
include(cmake/Package.cmake)
