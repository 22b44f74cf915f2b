#pragma once
// kAuto's planning time on the paper's short tasks, phase by phase (auto_phases.cpp):
// `planner_bench --auto-phases [R]`.

#include <string>

namespace gantry::bench {

// Prints the table (markdown) of the tasks in `tasks_dir`, warm figures the median of R runs.
void auto_phases_table(const std::string& tasks_dir, int repeats);

}  // namespace gantry::bench
