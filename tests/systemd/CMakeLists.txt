# Tests of systemd/: the unit files.

# systemd-analyze verify / security on systemd/gantryd.service. A missing systemd-analyze fails
# the test; exit 77 (skipped) only with GANTRY_NO_SYSTEMD=1, for machines that cannot have it.
set(gantryd_binary "")
if(TARGET gantryd)
  set(gantryd_binary $<TARGET_FILE:gantryd>)
endif()
add_test(NAME daemon_systemd_units
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_check.sh ${PROJECT_SOURCE_DIR}/systemd ${gantryd_binary})
set_tests_properties(daemon_systemd_units PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
