# Tests of daemon/config: the configuration file, machines of 1 to 6 axes, dual-drive axes.

gantry_test(daemon_config_test config_test.cpp)
target_link_libraries(daemon_config_test PRIVATE gantryd_pure gantry_test_support)
target_compile_definitions(daemon_config_test PRIVATE
  GANTRY_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/gantryd.toml")

# Machines of 1 to 6 axes: configuration, decoder, assembler, encoder (docs/configuration.md).
gantry_test(daemon_axes_test axes_test.cpp)
target_link_libraries(daemon_axes_test PRIVATE gantryd_pure gantry_test_support)
target_compile_definitions(daemon_axes_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(daemon_dual_drive_config_test dual_drive_config_test.cpp)
target_link_libraries(daemon_dual_drive_config_test PRIVATE gantryd_pure gantry_test_support)
target_compile_definitions(daemon_dual_drive_config_test PRIVATE
  GANTRY_DUAL_EXAMPLE="${PROJECT_SOURCE_DIR}/examples/gantry-dual-x.toml")
