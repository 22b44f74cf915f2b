// gantryd: the gantry's real-time setpoint streamer (see README.md and docs/operations.md).

#include <cstring>
#include <iostream>
#include <string>

#include "app.hpp"

namespace {
const char* kHelp =
    "usage: gantryd --config FILE [options]\n\n"
    "Runs the gantry: boots and configures the CANopen drives, takes jobs from the CAN bus\n"
    "(docs/job-protocol.md) and streams their setpoints at the configured cycle.\n\n"
    "Options:\n"
    "  --config FILE      the configuration (docs/configuration.md); required\n"
    "  --check-config     check the configuration and exit (0 = usable)\n"
    "  --job JOB.toml     run this job file once the drives are enabled\n"
    "  --power-on         enable the drives as soon as they are booted (else: POWER command)\n"
    "  --exit-when-done   exit when the --job has ended (exit code 0 = completed)\n"
    "  --record DIR       with the in-process bus: write planned vs executed setpoints to DIR\n"
    "  --log-level L      trace, debug, info (default), warn, error\n"
    "  --help             this text\n";
}

int main(int argc, char** argv) {
  gantry::gantryd::AppOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= argc) {
        std::cerr << "gantryd: " << a << " needs a value\n";
        std::exit(gantry::gantryd::kExitUsage);
      }
      out = argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::cout << kHelp;
      return gantry::gantryd::kExitOk;
    } else if (a == "--config") {
      value(o.config_path);
    } else if (a == "--check-config") {
      o.check_only = true;
    } else if (a == "--job") {
      std::string v;
      value(v);
      o.job = v;
    } else if (a == "--power-on") {
      o.power_on = true;
    } else if (a == "--exit-when-done") {
      o.exit_when_done = true;
    } else if (a == "--record") {
      std::string v;
      value(v);
      o.record = v;
    } else if (a == "--log-level") {
      value(o.log_level);
    } else {
      std::cerr << "gantryd: unknown option " << a << " (see --help)\n";
      return gantry::gantryd::kExitUsage;
    }
  }
  if (o.config_path.empty()) {
    std::cerr << "gantryd: --config FILE is required (see --help)\n";
    return gantry::gantryd::kExitUsage;
  }
  return gantry::gantryd::run(o);
}
