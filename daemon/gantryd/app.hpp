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

// gantryd's exit codes (packaging/man/gantryd.extra, "Exit status", says them to the user; the
// numbers are an interface: systemd units and scripts test them).
enum ExitCode : int {
  kExitOk = 0,           // SIGTERM / SIGINT, --check-config usable, or the --job completed
  kExitJobRefused = 1,   // the --job was refused (outside the workspace or limits, too large)
  kExitUsage = 2,        // bad command line, configuration, job file, bus, or drives not booted
  kExitFault = 3,        // the --job ended in ErrorStop (--exit-when-done)
  kExitNotRealtime = 4,  // [cycle] require_realtime = true, but real time was not granted
};

// Runs gantryd to its end; returns the process exit code.
ExitCode run(const AppOptions& options);

}  // namespace gantry::gantryd
