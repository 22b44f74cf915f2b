# What gantryd as a whole refuses (docs/bad-input.md), across its parsers, state machine and
# start-up. The daemon's folders have their tests beside this one: protocol/, motion/, config/,
# runtime/, gantryd/ (the program end to end), gantryctl/.

# docs/bad-input.md: every bad input tried on the code that refuses it (decoder, assembler, state
# machine, machine check, job file and configuration parsers, gantryd's start-up), rendered as a
# table and compared with the page; GANTRY_UPDATE_DOCS=1 rewrites the page's table. One file per
# area of rows (bad_input_rows.hpp).
gantry_test(daemon_bad_input_table_test bad_input_table_test.cpp bad_input_config.cpp
            bad_input_startup.cpp bad_input_gantryctl.cpp)
target_link_libraries(daemon_bad_input_table_test PRIVATE gantryd_pure gantryd_runtime
                      gantryctl_commands)
target_compile_definitions(daemon_bad_input_table_test PRIVATE
  GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GANTRY_GANTRYD="$<TARGET_FILE:gantryd>")
add_dependencies(daemon_bad_input_table_test gantryd)
