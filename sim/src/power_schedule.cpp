#include "gantry/sim/power_schedule.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <utility>

namespace gantry::sim {

namespace {

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  for (;;) {
    const std::size_t at = s.find(sep);
    parts.push_back(s.substr(0, at));
    if (at == std::string_view::npos) return parts;
    s.remove_prefix(at + 1);
  }
}

bool parse_node(std::string_view s, unsigned* node) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *node);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && *node >= 1 && *node <= 127;
}

// Seconds, 0..1e6, into ns.
bool parse_seconds(std::string_view s, std::int64_t* ns) {
  const std::string text(s);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < 0 || v > 1e6) {
    return false;
  }
  *ns = static_cast<std::int64_t>(std::llround(v * 1e9));
  return true;
}

Error bad(std::string message) { return {ErrorCode::kBadInput, std::move(message)}; }

}  // namespace

Status apply_power_option(std::string_view option, std::string_view value,
                          std::vector<DriveConfig>* drives) {
  const std::string name(option);
  const auto parts = split(value, ':');
  const bool late = option == "--late", absent = option == "--absent",
             vanish = option == "--vanish";
  const std::size_t want_min = absent ? 1 : 2, want_max = vanish ? 3 : want_min;
  if ((!late && !absent && !vanish) || parts.size() < want_min || parts.size() > want_max) {
    return bad(name + ": '" + std::string(value) + "' is not " +
               (late     ? "NODE:SECONDS"
                : absent ? "NODE"
                         : "NODE:AT[:FOR]"));
  }
  unsigned node = 0;
  if (!parse_node(parts[0], &node)) {
    return bad(name + ": '" + std::string(parts[0]) + "' is not a node id (1..127)");
  }
  DriveConfig* d = nullptr;
  for (DriveConfig& c : *drives) {
    if (c.node_id == node) d = &c;
  }
  if (!d) {
    return bad(name + ": node " + std::to_string(node) + " is not simulated (see --nodes)");
  }
  std::int64_t t[2] = {0, -1};
  for (std::size_t i = 1; i < parts.size(); ++i) {
    if (!parse_seconds(parts[i], &t[i - 1])) {
      return bad(name + ": '" + std::string(parts[i]) + "' is not a number of seconds (0..1e6)");
    }
  }
  if (late) d->power_on_ns = t[0];
  if (absent) d->power_on_ns = -1;
  if (vanish) {
    d->power_off_ns = t[0];
    d->power_off_for_ns = parts.size() == 3 ? t[1] : -1;
  }
  return Status::ok();
}

}  // namespace gantry::sim
