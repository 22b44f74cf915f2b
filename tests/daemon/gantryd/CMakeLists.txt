# gantryd as a whole, on the in-process bus with simulated drives (threads, ring, RT loop).
add_test(NAME gantryd_inprocess_run
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/inprocess_run_test.sh $<TARGET_FILE:gantryd>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/run)
set_tests_properties(gantryd_inprocess_run PROPERTIES LABELS "integration;threaded" TIMEOUT 120
                     RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# [planning] windowed_budget reaches a job file's plan, and the planning line says so.
add_test(NAME gantryd_windowed_budget_log
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/windowed_budget_log_test.sh $<TARGET_FILE:gantryd>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/windowed_budget)
set_tests_properties(gantryd_windowed_budget_log PROPERTIES LABELS "integration;threaded"
                     TIMEOUT 120 RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# SIGHUP / SIGPIPE mid-job (the job completes) and a stopped process (a late wake-up: a fault).
add_test(NAME gantryd_signals
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/signals_test.sh $<TARGET_FILE:gantryd>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/signals)
set_tests_properties(gantryd_signals PROPERTIES LABELS integration TIMEOUT 120
                     RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# gantryctl jog through the control socket: --for, SIGINT, the soft limit, a refusal.
add_test(NAME gantryctl_jog
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/jog_cli_test.sh $<TARGET_FILE:gantryd>
                 $<TARGET_FILE:gantryctl> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/jog_cli)
set_tests_properties(gantryctl_jog PROPERTIES LABELS integration TIMEOUT 60
                     RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)

# [cycle] require_realtime: refuse to start (exit 4) without what real time needs.
add_test(NAME gantryd_require_realtime
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/require_realtime_test.sh $<TARGET_FILE:gantryd>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/require_realtime)
set_tests_properties(gantryd_require_realtime PROPERTIES LABELS integration TIMEOUT 60)

# The README's demo (scripts/demo.sh) on this build: plan, run, trace fetched and plotted.
add_test(NAME gantry_demo COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/demo_test.sh ${PROJECT_SOURCE_DIR}
                                  ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/demo)
set_tests_properties(gantry_demo PROPERTIES LABELS integration TIMEOUT 240 RESOURCE_LOCK gantry_rt RUN_SERIAL TRUE)
