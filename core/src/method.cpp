#include "gantry/method.hpp"

namespace gantry {

const char* to_string(Method m) {
  switch (m) {
    case Method::k434:
      return "434";
    case Method::k445:
      return "445";
    case Method::k545:
      return "545";
    case Method::k5455:
      return "5455";
  }
  return "?";
}

std::optional<Method> parse_method(std::string_view s) {
  for (Method m : kAllMethods) {
    if (s == to_string(m)) return m;
  }
  return std::nullopt;
}

int min_via_points(Method m) {
  switch (m) {
    case Method::k434:
      return 3;
    case Method::k445:
      return 2;
    case Method::k545:
      return 3;
    case Method::k5455:
      return 4;
  }
  return 4;
}

bool can_impose_start_jerk(Method m) { return m == Method::k545 || m == Method::k5455; }
bool can_impose_end_jerk(Method m) { return m == Method::k5455; }
bool jerk_continuous(Method m) { return m != Method::k434; }

std::vector<int> segment_degrees(Method m, int segments) {
  std::vector<int> d;
  fill_segment_degrees(m, segments, d);
  return d;
}

void fill_segment_degrees(Method m, int segments, std::vector<int>& d) {
  d.assign(segments > 0 ? segments : 0, 4);
  if (segments <= 0) return;
  switch (m) {
    case Method::k434:
      for (int k = 1; k + 1 < segments; ++k) d[k] = 3;
      d.front() = 4;
      d.back() = 4;
      break;
    case Method::k445:
      d.back() = 5;
      break;
    case Method::k545:
      d.front() = 5;
      d.back() = 5;
      break;
    case Method::k5455:
      d.front() = 5;
      d.back() = 5;
      if (segments >= 2) d[segments - 2] = 5;
      break;
  }
}

}  // namespace gantry
