add_library(gantryctl_commands STATIC
  arguments.cpp
  input_file.cpp
  eds_command.cpp
  plan_command.cpp
  plan_output.cpp
  bus_commands.cpp
  machine_axes.cpp
  control_client.cpp
  trace_command.cpp
  mode_fit.cpp
  identify_command.cpp
)
target_include_directories(gantryctl_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gantryctl_commands PUBLIC gantry_core gantryd_pure gantry_socketcan PRIVATE nlohmann_json::nlohmann_json)
gantry_warnings(gantryctl_commands)

add_executable(gantryctl main.cpp)
target_link_libraries(gantryctl PRIVATE gantryctl_commands)
# Every symbol bound at start-up, not at its first call: the planner's first calls into NLopt,
# libm and the C++ runtime would otherwise resolve their symbols inside planning_ms
# (docs/planning.md, "Planning time where the user meets it").
target_link_options(gantryctl PRIVATE -Wl,-z,now)
gantry_warnings(gantryctl)
install(TARGETS gantryctl RUNTIME DESTINATION bin)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_run.py DESTINATION share/gantryd)
