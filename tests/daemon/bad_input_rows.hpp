#pragma once
// What the parts of the bad-input table (docs/bad-input.md) share: a row, the files they read and
// write, and the configuration they edit line by line. Each area's rows are made in its own file
// (bad_input_table_test.cpp: bus frames and job files; bad_input_config.cpp: the configuration;
// bad_input_startup.cpp: gantryd's start-up, file owners and the control socket;
// bad_input_gantryctl.cpp: gantryctl's own checks of its command line); the table test
// puts them together in that order.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/config/config.hpp"

namespace gantry::daemon::bad_input {

struct Row {
  std::string input, where, response;
};
using Rows = std::vector<Row>;

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

inline std::string code_span(const std::string& s) { return "`" + s + "`"; }

// --- editing a TOML text line by line ---------------------------------------------------------

struct Edited {
  std::string text;
  int line = 0;  // 1-based line where the replacement starts
};

// `text` with `drop` lines (-1: every line to the end) replaced by `replacement` (which may
// hold several lines, or none), starting at the first line that starts with `start`; an empty
// `start` inserts the replacement before line 1.
inline Edited edit(const std::string& text, const std::string& start,
                   const std::string& replacement, int drop = 1) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::size_t at = 0;
  if (start.empty()) {
    drop = 0;
  } else {
    at = std::find_if(lines.begin(), lines.end(),
                      [&](const std::string& l) { return l.rfind(start, 0) == 0; }) -
         lines.begin();
    EXPECT_LT(at, lines.size()) << "no line starts with " << start;
    if (at >= lines.size()) return {text, 0};
  }
  const std::size_t end =
      drop < 0 ? lines.size() : std::min(lines.size(), at + static_cast<std::size_t>(drop));
  std::vector<std::string> out(lines.begin(), lines.begin() + static_cast<long>(at));
  std::istringstream r(replacement);
  for (std::string l; std::getline(r, l);) out.push_back(l);
  out.insert(out.end(), lines.begin() + static_cast<long>(end), lines.end());
  std::string joined;
  for (const auto& l : out) joined += l + "\n";
  return {joined, static_cast<int>(at) + 1};
}

inline std::string example_text() { return read_text(GANTRY_SOURCE_DIR "/systemd/gantryd.toml"); }

inline config::Config parsed(const std::string& text) {
  auto r = config::parse_config(text, "gantryd.toml");
  EXPECT_TRUE(r.is_ok()) << (r.is_ok() ? "" : r.error().message);
  return r.is_ok() ? r.value().config : config::Config{};
}

// The four-point job of the job-file rows and of gantryd's start-up (--job).
inline constexpr const char* kJobFile =
    "name = \"four-point\"\n"
    "method = \"5455\"\n"
    "points = [\n"
    "  [  0.0,   0.0,  0.0],\n"
    "  [ 50.0,  20.0,  5.0],\n"
    "  [120.0,  60.0, 10.0],\n"
    "  [200.0, 100.0,  0.0],\n"
    "]\n";

// `points = [...]` with `n` via points on a line along x, inside the workspace.
inline std::string many_points(int n) {
  std::string t = "points = [";
  for (int i = 0; i < n; ++i) t += "[" + std::to_string(i % 400) + ", 0, 0], ";
  return t + "]";
}

Rows config_rows();
Rows startup_rows();
Rows owner_rows();
Rows control_socket_rows();
Rows gantryctl_rows();

}  // namespace gantry::daemon::bad_input
