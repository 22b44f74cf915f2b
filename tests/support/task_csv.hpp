#pragma once
// Reads the task files of docs/tasks/: '#' comment lines, one header line, then one via point per
// line as comma-separated coordinates [mm].

#include <Eigen/Core>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/planner.hpp"

namespace gantry::bench {

inline Eigen::MatrixXd read_task_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  Eigen::MatrixXd m(rows.size(), rows.empty() ? 0 : rows[0].size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t j = 0; j < rows[i].size(); ++j) m(i, j) = rows[i][j];
  }
  return m;
}

// A task of docs/tasks planned as the paper's comparison plans it: Table 2's limits on every
// axis. `dir` is the tasks folder (GANTRY_TASKS_DIR in the targets that use it).
inline PlanRequest paper_task(const std::string& dir, const std::string& name, Method m) {
  PlanRequest r;
  r.method = m;
  r.via_points = read_task_csv(dir + "/" + name + ".csv");
  r.limits = Limits::symmetric(static_cast<int>(r.via_points.cols()), 225, 2400, 2400);
  return r;
}

}  // namespace gantry::bench
