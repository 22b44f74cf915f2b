#pragma once
// kAuto's planning time on the paper's short tasks, phase by phase (auto_phases.cpp):
// `planner_bench --auto-phases [R]`.

#include <string>

namespace gantry::bench {

// Prints the table (markdown) of the tasks in `tasks_dir`, warm figures the median of R runs;
// false if kAuto's plan of a task did not cost exactly the phases timed (they are then not
// kAuto's: the budgets or the phases have changed in core/src/planning).
bool auto_phases_table(const std::string& tasks_dir, int repeats);

}  // namespace gantry::bench
