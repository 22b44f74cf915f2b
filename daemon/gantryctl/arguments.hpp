#pragma once
// A small option parser for gantryctl's sub-commands: `--name value`, `--name=value` and bare
// flags, each option declared once with its help line, unknown options refused by name.

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace gantry::cli {

struct OptionSpec {
  std::string name;        // without the leading dashes
  std::string value_name;  // empty for a flag
  std::string help;
};

class Arguments {
 public:
  // Parses argv[first..argc); on error returns a one-line message.
  static std::optional<std::string> parse(const std::vector<OptionSpec>& specs, int argc,
                                          char** argv, int first, Arguments& out);
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  std::optional<std::string> get(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

std::string format_help(const std::string& usage, const std::vector<OptionSpec>& specs);

}  // namespace gantry::cli
