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

add_subdirectory(core)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(daemon)

if(GANTRY_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# Install rules and the Debian package (cpack -G DEB in the build folder): binaries, the systemd
# unit, the sysusers file for the dedicated user, the systemd-networkd files for can0 and the
# example configuration.
include(GNUInstallDirs)
install(FILES systemd/gantryd.service DESTINATION lib/systemd/system)
install(FILES systemd/gantryd.sysusers DESTINATION lib/sysusers.d RENAME gantryd.conf)
install(FILES systemd/80-can0.network systemd/80-can0.link DESTINATION lib/systemd/network)
# 0640: root:gantryd once the package's postinst has made the group (systemd/gantryd.postinst).
install(FILES systemd/gantryd.toml DESTINATION /etc/gantryd PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ)
install(FILES docs/gantryd.dbc DESTINATION ${CMAKE_INSTALL_DOCDIR})
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME gantryd)
set(CPACK_PACKAGE_CONTACT "gantryd maintainers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Real-time continuous-jerk setpoint streamer for CANopen gantry drives")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_CONFFILES /etc/gantryd/gantryd.toml)
configure_file(systemd/gantryd.postinst ${CMAKE_BINARY_DIR}/deb/postinst COPYONLY)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_BINARY_DIR}/deb/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
