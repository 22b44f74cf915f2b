#pragma once
// Configurations of machines with 1 to 6 axes for the tests: the demo configuration
// (examples/demo.toml, the in-process bus) with its [axes.*] and [drives.*] tables replaced by
// one table per axis named, on nodes 1, 2, ... in that order.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace gantry::test {

// The [axes.<name>] table of a demo axis: 1000 counts/mm, workspace [-10, max_mm], the demo's
// limits (225 mm/s, 2400 mm/s^2, 2400 mm/s^3).
inline std::string demo_axis_table(const std::string& name, int node, double max_mm = 300.0) {
  std::ostringstream t;
  t << "[axes." << name << "]\nnode_id = " << node
    << "\ncounts_per_mm = 1000.0\nmin_mm = -10.0\nmax_mm = " << max_mm
    << "\nvelocity = 225\nacceleration = 2400\njerk = 2400\n\n";
  return t.str();
}

// The demo configuration's text with the axes `names` (x, y, z, a, b, c) instead of its own. Its
// 1 ms cycle carries up to four drives' PDOs on 1 Mbit/s: more drives get a 2 ms cycle.
inline std::string demo_config_with_axes(const std::vector<std::string>& names,
                                         const std::string& extra = "", int drives = 0) {
  std::ifstream in(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  text = text.substr(0, text.find("[axes.x]"));
  if ((drives > 0 ? drives : static_cast<int>(names.size())) > 4) {
    text.replace(text.find("period_us = 1000"), 16, "period_us = 2000");
  }
  int node = 1;
  for (const auto& n : names) text += demo_axis_table(n, node++);
  return text + extra;
}

}  // namespace gantry::test
