#pragma once
// A small option parser for gantryctl's sub-commands: `--name value`, `--name=value` and bare
// flags, each option declared once with its help line, unknown options refused by name.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "gantry/result.hpp"

namespace gantry::cli {

struct OptionSpec {
  std::string name;        // without the leading dashes
  std::string value_name;  // empty for a flag
  std::string help;
};

class Arguments {
 public:
  // Parses argv[first..argc); on error kBadInput and a one-line message.
  static Result<Arguments> parse(const std::vector<OptionSpec>& specs, int argc, char** argv,
                                 int first);
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  // The last value given (an option given twice takes the second).
  std::optional<std::string> get(const std::string& name) const;
  // Every value given, in order (for options that may be repeated).
  std::vector<std::string> get_all(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> all_;
  std::vector<std::string> positional_;
};

std::string format_help(const std::string& usage, const std::vector<OptionSpec>& specs);

}  // namespace gantry::cli
