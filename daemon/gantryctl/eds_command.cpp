#include "eds_command.hpp"

#include "arguments.hpp"
#include "gantry/canopen/eds_check.hpp"
#include "gantry/config/config.hpp"
#include "gantry/config/drive_eds.hpp"
#include "gantry/config/drive_setup.hpp"
#include "input_file.hpp"
#include "plan_command.hpp"

namespace gantry::cli {

namespace {

const char* kUsage =
    "usage: gantryctl check-eds FILE [--config gantryd.toml] [--node N]\n\n"
    "Checks that a drive described by the EDS FILE (CiA 306) accepts the boot gantryd runs on\n"
    "it: every object the boot reads, writes or maps into a PDO exists with the right access,\n"
    "data type and PDO mapping, and the vendor writes ([[drives.<node>.sdo]]) fit. Without\n"
    "--config the boot of the defaults (node 1, or --node) is checked; with it, the boot of\n"
    "every axis's node, or of --node only. Prints \"ok\" or every refusal, one a line.\n"
    "Exit status: 0 ok, 1 refused, 2 bad command line or an unreadable or malformed file.";

const std::vector<OptionSpec> kOptions = {
    {"config", "FILE", "gantryd's configuration: the boot of its drives (and vendor writes)"},
    {"node", "N", "the node id whose boot is checked (1..127)"},
    {"help", "", "this text"},
};

}  // namespace

int run_check_eds(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  auto given = Arguments::parse(kOptions, argc, argv, first);
  if (!given) {
    err << "gantryctl check-eds: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(kUsage, kOptions);
    return kExitOk;
  }
  if (args.positional().size() != 1) {
    err << "gantryctl check-eds: give one EDS file (see --help)\n";
    return kExitUsage;
  }
  int node = 0;
  if (auto n = args.get("node")) {
    char* end = nullptr;
    const long v = std::strtol(n->c_str(), &end, 10);
    if (n->empty() || *end != '\0' || v < 1 || v > 127) {
      err << "gantryctl check-eds: --node: \"" << *n << "\" is not a node id 1..127\n";
      return kExitUsage;
    }
    node = static_cast<int>(v);
  }
  const std::string path = args.positional()[0];
  auto text = read_file(path);
  if (!text) {
    err << "gantryctl check-eds: " << text.error().message << "\n";
    return kExitUsage;
  }
  const canopen::eds::ParseResult eds = canopen::eds::parse(text.value(), path);
  if (!eds.ok()) {
    err << "gantryctl check-eds: " << eds.error->message() << "\n";
    return kExitUsage;
  }

  std::vector<std::string> refusals;
  if (auto config_path = args.get("config")) {
    auto config_text = read_file(*config_path);
    if (!config_text) {
      err << "gantryctl check-eds: " << config_text.error().message << "\n";
      return kExitUsage;
    }
    auto loaded = daemon::config::parse_config(config_text.value(), *config_path);
    if (!loaded) {
      err << "gantryctl check-eds: " << loaded.error().message << "\n";
      return kExitUsage;
    }
    daemon::config::Config& c = loaded.value().config;
    bool found = false;
    for (const daemon::config::BusDrive& bd : c.bus_drives()) {
      if (node != 0 && bd.node_id != node) continue;
      found = true;
      for (auto& d : c.drives) {
        if (d.node_id != bd.node_id) continue;
        for (auto& r : daemon::config::resolve_vendor_writes(d, eds.eds, c.source)) {
          refusals.push_back(std::move(r));
        }
      }
      for (auto& r : canopen::check_boot_against_eds(eds.eds, daemon::config::drive_setup(c, bd))) {
        refusals.push_back(std::move(r));
      }
    }
    if (!found) {
      err << "gantryctl check-eds: --node " << node << " is none of the axes' node ids in "
          << *config_path << "\n";
      return kExitUsage;
    }
  } else {
    canopen::DriveSetup setup;
    if (node != 0) setup.node_id = static_cast<std::uint8_t>(node);
    refusals = canopen::check_boot_against_eds(eds.eds, setup);
  }
  if (refusals.empty()) {
    out << "ok\n";
    return kExitOk;
  }
  for (const auto& r : refusals) out << r << "\n";
  return kExitRefused;
}

}  // namespace gantry::cli
