gantry_test(plan_command_test plan_command_test.cpp)
target_link_libraries(plan_command_test PRIVATE gantryctl_commands nlohmann_json::nlohmann_json
                      gantry_alloc_counter)
target_compile_definitions(plan_command_test PRIVATE
  GANTRY_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/gantryd.toml")

# The binary itself, as a newcomer runs it: the example job plans and exits 0.
add_test(NAME gantryctl_plan_example
         COMMAND gantryctl plan --job ${PROJECT_SOURCE_DIR}/examples/pick-and-place.toml --quiet)
set_tests_properties(gantryctl_plan_example PROPERTIES LABELS cli)
add_test(NAME gantryctl_plan_missing_file COMMAND gantryctl plan --points /nonexistent.csv --durations 1)
set_tests_properties(gantryctl_plan_missing_file PROPERTIES WILL_FAIL TRUE LABELS cli)

gantry_test(eds_command_test eds_command_test.cpp)
target_link_libraries(eds_command_test PRIVATE gantryctl_commands)
target_compile_definitions(eds_command_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(machine_axes_test machine_axes_test.cpp)
target_link_libraries(machine_axes_test PRIVATE gantryctl_commands)
target_compile_definitions(machine_axes_test PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

gantry_test(identify_command_test identify_command_test.cpp)
target_link_libraries(identify_command_test PRIVATE gantryctl_commands gantry_sim)
