#include "arguments.hpp"

#include <sstream>
#include <utility>

namespace gantry::cli {

Result<Arguments> Arguments::parse(const std::vector<OptionSpec>& specs, int argc, char** argv,
                                   int first) {
  const auto refuse = [](std::string why) { return Error{ErrorCode::kBadInput, std::move(why)}; };
  Arguments out;
  for (int i = first; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      out.positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2), value;
    bool inline_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const OptionSpec* spec = nullptr;
    for (const auto& s : specs) {
      if (s.name == name) spec = &s;
    }
    if (!spec) return refuse("unknown option --" + name + " (see --help)");
    if (spec->value_name.empty()) {
      if (inline_value) return refuse("option --" + name + " takes no value");
      out.values_[name] = "";
      continue;
    }
    if (!inline_value) {
      if (i + 1 >= argc) {
        return refuse("option --" + name + " needs a value (" + spec->value_name + ")");
      }
      value = argv[++i];
    }
    out.values_[name] = value;
    out.all_[name].push_back(value);
  }
  return out;
}

std::optional<std::string> Arguments::get(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> Arguments::get_all(const std::string& name) const {
  const auto it = all_.find(name);
  if (it == all_.end()) return {};
  return it->second;
}

std::string format_help(const std::string& usage, const std::vector<OptionSpec>& specs) {
  std::ostringstream os;
  os << usage << "\n\nOptions:\n";
  for (const auto& s : specs) {
    std::string left = "  --" + s.name + (s.value_name.empty() ? "" : " " + s.value_name);
    if (left.size() < 28)
      left.resize(28, ' ');
    else
      left += "\n" + std::string(28, ' ');
    os << left << s.help << "\n";
  }
  return os.str();
}

}  // namespace gantry::cli
