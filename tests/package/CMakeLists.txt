# The Debian package (cmake/Package.cmake): built and checked by lintian, then installed,
# upgraded, removed and purged in a private mount namespace; and the manual pages it ships
# against the programs' --help.

# cpack installs from the build folder: it needs the whole build (programs, gzipped pages).
add_test(NAME deb_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deb_package_test.sh ${PROJECT_BINARY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/deb)
set_tests_properties(deb_package PROPERTIES LABELS "integration;package" TIMEOUT 300
                     RUN_SERIAL TRUE FIXTURES_SETUP gantry_deb)

# dpkg -i, upgrades, dpkg -r and dpkg -P of that package, in a mount namespace of overlays (the
# machine's own system stays as it is); root only, else skipped.
add_test(NAME deb_install
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deb_install_test.sh ${CMAKE_CURRENT_BINARY_DIR}/deb)
set_tests_properties(deb_install PROPERTIES LABELS "integration;package" TIMEOUT 300
                     RUN_SERIAL TRUE FIXTURES_REQUIRED gantry_deb SKIP_RETURN_CODE 77)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME manpages_match_help
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/manpages.py check
                   --bin gantryd=$<TARGET_FILE:gantryd> --bin gantryctl=$<TARGET_FILE:gantryctl>
                   --bin gantry-sim=$<TARGET_FILE:gantry-sim>)
  set_tests_properties(manpages_match_help PROPERTIES LABELS "unit;package" TIMEOUT 60)
endif()
