#pragma once
// Names, units and limits of the constrained quantities (r = 1 velocity, 2 acceleration,
// 3 jerk), for the planner's messages. Internal to core/src/planning.

#include <sstream>
#include <string>
#include <vector>

#include "gantry/planner.hpp"

namespace gantry::planning {

inline std::string fmt(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

inline const char* quantity_name(int r) {
  return r == 1 ? "velocity" : (r == 2 ? "acceleration" : "jerk");
}
inline const char* quantity_unit(int r) { return r == 1 ? "mm/s" : (r == 2 ? "mm/s^2" : "mm/s^3"); }
inline const char* quantity_symbol(int r) { return r == 1 ? "v" : (r == 2 ? "a" : "j"); }

inline void limits_of(const AxisLimits& l, int r, double& lo, double& hi) {
  lo = r == 1 ? l.v_min : (r == 2 ? l.a_min : l.j_min);
  hi = r == 1 ? l.v_max : (r == 2 ? l.a_max : l.j_max);
}

inline double value_or_zero(const std::vector<double>& v, int axis) {
  return v.empty() ? 0.0 : v[axis];
}

}  // namespace gantry::planning
