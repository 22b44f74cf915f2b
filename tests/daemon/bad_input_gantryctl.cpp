// The rows of docs/bad-input.md for gantryctl's own checks of its command line, before anything
// is sent: identify --excite's move (its axis, distance and velocity) and the options it excludes.

#include <sstream>
#include <string>
#include <vector>

#include "bad_input_rows.hpp"
#include "identify_command.hpp"
#include "plan_command.hpp"

namespace gantry::daemon::bad_input {

Rows gantryctl_rows() {
  struct Case {
    std::string what;
    std::vector<std::string> args;  // after "gantryctl identify"
  };
  const std::vector<Case> cases = {
      {"an axis the machine does not have", {"--axis", "q", "--excite"}},
      {"a distance that is no number", {"--axis", "x", "--excite", "--distance", "abc"}},
      {"a distance of 0", {"--axis", "x", "--excite", "--distance", "0"}},
      {"a distance below the 1 um step", {"--axis", "x", "--excite", "--distance", "0.0004"}},
      {"a distance beyond the frame's field", {"--axis", "x", "--excite", "--distance", "3e6"}},
      {"a velocity of 0", {"--axis", "x", "--excite", "--velocity", "0"}},
      {"a velocity beyond the frame's field", {"--axis", "x", "--excite", "--velocity", "7000"}},
      {"a distance without --excite", {"--axis", "x", "--distance", "1"}},
      {"--excite with a trace file", {"--axis", "x", "--excite", "--from-trace", "run.csv"}},
  };
  Rows rows;
  for (const Case& c : cases) {
    std::vector<std::string> args = {"gantryctl", "identify"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    std::vector<char*> argv;
    std::string shown = "gantryctl identify";
    for (auto& a : args) argv.push_back(a.data());
    for (const auto& a : c.args) shown += " " + a;
    std::ostringstream out, err;
    const int rc = cli::run_identify(static_cast<int>(argv.size()), argv.data(), 2, out, err);
    EXPECT_EQ(rc, cli::kExitUsage) << shown;
    EXPECT_EQ(out.str(), "") << shown;
    std::string line = err.str();
    EXPECT_FALSE(line.empty()) << shown;
    if (!line.empty() && line.back() == '\n') line.pop_back();
    rows.push_back({c.what + ": " + code_span(shown), "gantryctl (before sending)",
                    "exit 2, " + code_span(line) + ", nothing sent"});
  }
  return rows;
}

}  // namespace gantry::daemon::bad_input
