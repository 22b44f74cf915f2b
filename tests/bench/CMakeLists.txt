# The job sets, task-file reader and search alternatives the benchmarks share with the tests are
# in tests/support (gantry_test_support, gantry_search_alternatives: tests/CMakeLists.txt).
# Benchmarks (Google Benchmark) and bench binaries, built when GANTRY_BENCHMARKS is on.
if(GANTRY_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(soak_bench soak_bench.cpp)
  target_link_libraries(soak_bench PRIVATE gantryd_runtime)
  target_compile_definitions(soak_bench PRIVATE GANTRY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gantry_warnings(soak_bench)
  # A short soak in CI: 10^5 cycles at 500 us (about a minute); GANTRY_SOAK_CYCLES sets another
  # length at run time.
  add_test(NAME soak_short
           COMMAND sh -c "exec \"$0\" --cycles \"\${GANTRY_SOAK_CYCLES:-100000}\" --period-us 500"
                   $<TARGET_FILE:soak_bench>)
  set_tests_properties(soak_short PROPERTIES LABELS "integration;soak" TIMEOUT 600 RUN_SERIAL TRUE)
  add_executable(rt_loop_bench rt_loop_bench.cpp)
  target_link_libraries(rt_loop_bench PRIVATE gantryd_runtime)
  gantry_warnings(rt_loop_bench)
  add_executable(interpolation_bench interpolation_bench.cpp)
  target_link_libraries(interpolation_bench PRIVATE gantry_core benchmark::benchmark)
  gantry_warnings(interpolation_bench)
  add_executable(planner_bench planner_bench.cpp auto_phases.cpp windowed_budget.cpp)
  target_link_libraries(planner_bench PRIVATE gantry_core gantry_search_alternatives benchmark::benchmark)
  target_compile_definitions(planner_bench PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")
  # The phase table's phases are kAuto's (one run each, well under a second).
  add_test(NAME planner_bench_auto_phases COMMAND planner_bench --auto-phases 1)
  set_tests_properties(planner_bench_auto_phases PROPERTIES LABELS unit TIMEOUT 120)
  gantry_warnings(planner_bench)
  add_executable(paper_comparison paper_comparison.cpp)
  target_link_libraries(paper_comparison PRIVATE gantry_core gantry_test_support)
  target_compile_definitions(paper_comparison PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")
  gantry_warnings(paper_comparison)
  add_executable(stop_ramp_bench stop_ramp_bench.cpp)
  target_link_libraries(stop_ramp_bench PRIVATE gantryd_pure benchmark::benchmark)
  gantry_warnings(stop_ramp_bench)
  add_executable(canopen_bench canopen_bench.cpp)
  target_link_libraries(canopen_bench PRIVATE gantry_canopen benchmark::benchmark)
  target_include_directories(canopen_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/drivers/canopen)
  gantry_warnings(canopen_bench)
endif()
if(GANTRY_BENCHMARKS)
  # The point-to-point tables of docs/planning.md (a bench binary printing markdown).
  add_executable(point_to_point_bench point_to_point_bench.cpp)
  target_link_libraries(point_to_point_bench PRIVATE gantry_core gantry_test_support NLopt::nlopt)
  gantry_warnings(point_to_point_bench)
endif()
if(GANTRY_BENCHMARKS)
  # Residual vibration of every method on gantry-sim's axis model (docs/vibration.md).
  add_executable(vibration_bench vibration_bench.cpp)
  target_link_libraries(vibration_bench PRIVATE gantry_core gantry_sim gantry_test_support)
  target_compile_definitions(vibration_bench PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")
  gantry_warnings(vibration_bench)
  # Vibration-aware timing of windowed plans against the global retiming (docs/vibration.md).
  add_executable(suppression_bench suppression_bench.cpp)
  target_link_libraries(suppression_bench PRIVATE gantry_core gantry_test_support)
  target_compile_definitions(suppression_bench PRIVATE GANTRY_TASKS_DIR="${PROJECT_SOURCE_DIR}/docs/tasks")
  gantry_warnings(suppression_bench)

  # One job from a CSV planned in-process (long jobs beyond gantryctl's caps), docs/planning.md.
  add_executable(plan_file_bench plan_file_bench.cpp)
  target_link_libraries(plan_file_bench PRIVATE gantry_core gantry_test_support)
  gantry_warnings(plan_file_bench)
endif()
