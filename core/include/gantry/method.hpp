#pragma once
// The four members of the interpolation family (see docs/math.md). The digits name the polynomial
// degrees of the first, the inner and the last segment(s).

#include <optional>
#include <string_view>
#include <vector>

namespace gantry {

enum class Method { k434, k445, k545, k5455 };

inline constexpr Method kAllMethods[] = {Method::k434, Method::k445, Method::k545, Method::k5455};

const char* to_string(Method m);                         // "434", "445", "545", "5455"
std::optional<Method> parse_method(std::string_view s);  // inverse of to_string

// Fewest via points the method can interpolate (5455: 4, 545 and 434: 3, 445: 2).
int min_via_points(Method m);
// Whether the method can impose a jerk value at the start / at the end of the trajectory.
bool can_impose_start_jerk(Method m);
bool can_impose_end_jerk(Method m);
// Whether jerk is continuous at every inner via point (all but 434).
bool jerk_continuous(Method m);
// Polynomial degree of each of the n segments.
std::vector<int> segment_degrees(Method m, int segments);
// The same into an existing vector (keeps its capacity: no allocation when re-planning).
void fill_segment_degrees(Method m, int segments, std::vector<int>& out);

}  // namespace gantry
