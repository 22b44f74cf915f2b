#pragma once
// gantryd assembled: configuration in, buses opened (SocketCAN, or the in-process bus with
// simulated drives), the RT thread, the planner thread and the housekeeping loop started, and
// a clean, controlled shutdown on SIGTERM. main.cpp parses the command line and runs this.

#include <optional>
#include <string>

namespace gantry::gantryd {

struct AppOptions {
  std::string config_path;
  bool check_only = false;            // parse and check the configuration, then exit
  std::optional<std::string> job;     // a job file to run once the drives are enabled
  bool power_on = false;              // enable the drives as soon as they are booted
  bool exit_when_done = false;        // exit after the job file's job ends (code says how)
  std::optional<std::string> record;  // in-process: write planned vs executed to this folder
  std::string log_level = "info";
};

// Returns the process exit code: 0 clean, 1 the job failed or was refused, 2 configuration or
// start-up error, 3 a fault stopped the machine (--exit-when-done), 4 real time required
// ([cycle] require_realtime) but not granted.
inline constexpr int kExitNotRealtime = 4;
int run(const AppOptions& options);

}  // namespace gantry::gantryd
