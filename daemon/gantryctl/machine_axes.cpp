#include "machine_axes.hpp"

#include "gantry/config/config.hpp"
#include "gantry/protocol/axes.hpp"
#include "input_file.hpp"

namespace gantry::cli {

OptionSpec config_option() {
  return {"config", "FILE",
          "gantryd's configuration: name the axes as its [axes.*] tables do (default x, y, z, a, "
          "b, c in axis order)"};
}

Result<std::vector<std::string>> machine_axis_names(const Arguments& args) {
  std::vector<std::string> names;
  auto path = args.get("config");
  if (!path) return names;
  auto text = read_file(*path);
  if (!text) return text.error();
  auto loaded = daemon::config::parse_config(text.value(), *path);
  if (!loaded) return loaded.error();
  for (const auto& a : loaded.value().config.axes) names.push_back(a.name);
  return names;
}

std::string axis_label(int a, const std::vector<std::string>& names) {
  if (a >= 0 && a < static_cast<int>(names.size())) return names[static_cast<std::size_t>(a)];
  if (names.empty() && a >= 0 && a < daemon::protocol::kMaxAxes) {
    return std::string(daemon::protocol::kAxisNames[static_cast<std::size_t>(a)]);
  }
  return "axis " + std::to_string(a);
}

std::optional<int> parse_axis(const std::string& text, const std::vector<std::string>& names) {
  const int count = names.empty() ? daemon::protocol::kMaxAxes : static_cast<int>(names.size());
  for (int a = 0; a < count; ++a) {
    if (text == axis_label(a, names)) return a;
  }
  if (text.size() == 1 && text[0] >= '0' && text[0] < '0' + count) return text[0] - '0';
  return std::nullopt;
}

}  // namespace gantry::cli
