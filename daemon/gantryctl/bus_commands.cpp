#include "bus_commands.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "arguments.hpp"
#include "control_client.hpp"
#include "gantry/job_file.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/ids.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/protocol_error.hpp"
#include "gantry/protocol/reply.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"
#include "machine_axes.hpp"
#include "plan_command.hpp"

namespace gantry::cli {

namespace proto = daemon::protocol;
using Clock = std::chrono::steady_clock;

namespace {

std::vector<OptionSpec> common_options() {
  return {
      {"interface", "IF", "CAN interface of the daemon (default can0)"},
      {"socket", "PATH",
       "send through gantryd's local control socket instead of the bus (e.g. "
       "/run/gantryd/control): every command, whatever [access] allows the bus"},
      {"base-id", "ID", "the job protocol's base CAN id (default 0x680)"},
      {"timeout", "S", "give up after S seconds without an answer (default 5; submit: per phase)"},
      {"help", "", "show this help"},
  };
}

// The way to the daemon: the CAN bus, or the local control socket (the same frames).
struct Link {
  std::unique_ptr<can::Bus> bus;
  can::SocketCanBus* can = nullptr;  // the bus, when it is SocketCAN
  ControlClient* local = nullptr;    // the bus, when it is the control socket
  proto::ProtocolIds ids;
  double timeout_s = 5.0;
};

int open_link(const Arguments& args, Link& link, std::ostream& err, const char* who) {
  if (args.has("socket") && args.has("interface")) {
    err << "gantryctl " << who << ": give --interface or --socket, not both\n";
    return kExitUsage;
  }
  const std::string ifname = args.get("interface").value_or("can0");
  if (auto b = args.get("base-id")) {
    try {
      link.ids.base = static_cast<std::uint32_t>(std::stoul(*b, nullptr, 0));
    } catch (...) {
      err << "gantryctl " << who << ": --base-id '" << *b << "' is not a number\n";
      return kExitUsage;
    }
    if (!proto::valid_base_id(link.ids.base)) {
      err << "gantryctl " << who << ": --base-id must lie in 0x680..0x6DE\n";
      return kExitUsage;
    }
  }
  if (auto t = args.get("timeout")) {
    try {
      link.timeout_s = std::stod(*t);
    } catch (...) {
      link.timeout_s = -1;
    }
    if (!(link.timeout_s > 0)) {
      err << "gantryctl " << who << ": --timeout expects a positive number of seconds\n";
      return kExitUsage;
    }
  }
  if (auto path = args.get("socket")) {
    auto c = ControlClient::connect(*path, link.ids.reply());
    if (!c) {
      err << "gantryctl " << who << ": " << c.error().message << "\n";
      return kExitUsage;
    }
    link.local = c.value().get();
    link.bus = std::move(c).value();
    return kExitOk;
  }
  can::SocketCanOptions o;
  o.filters = {can::Filter::exact(link.ids.reply())};
  o.tx_queue_capacity = 4096;
  auto bus = can::SocketCanBus::open(ifname, o);
  if (!bus) {
    err << "gantryctl " << who << ": " << bus.error().message << "\n";
    return kExitUsage;
  }
  link.can = bus.value().get();
  link.bus = std::move(bus).value();
  return kExitOk;
}

// The daemon's words when it closed the control socket (a refused peer, a bad message).
bool closed_by_daemon(const Link& link, std::ostream& err, const char* who) {
  if (!link.local || !link.local->closed()) return false;
  err << "gantryctl " << who << ": gantryd: " << *link.local->closed() << "\n";
  return true;
}

// Sends every frame, waiting out a full kernel queue instead of dropping anything.
bool send_all(Link& link, const std::vector<can::Frame>& frames, std::ostream& err) {
  if (!link.can) {  // the control socket: each frame is written whole, or the link is gone
    for (const auto& f : frames) {
      if (link.bus->send(f) == can::SendResult::kDropped) {
        err << "gantryctl: gantryd's control socket takes no more frames\n";
        return false;
      }
    }
    return true;
  }
  const auto give_up = Clock::now() + std::chrono::duration<double>(link.timeout_s);
  for (const auto& f : frames) {
    while (link.can->tx_queue_size() > 64) {
      link.bus->flush();
      if (Clock::now() > give_up) {
        err << "gantryctl: the bus does not take frames (is the interface up, is anyone there?)\n";
        return false;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (link.bus->send(f) == can::SendResult::kDropped) {
      err << "gantryctl: a frame was dropped by the bus layer\n";
      return false;
    }
  }
  while (link.can->tx_queue_size() > 0) {
    link.bus->flush();
    if (Clock::now() > give_up) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

// Next reply within the deadline, or nothing (also when the daemon closed the control socket).
std::optional<proto::Reply> next_reply(Link& link, Clock::time_point deadline) {
  while (Clock::now() < deadline) {
    link.bus->flush();
    while (auto f = link.bus->receive()) {
      if (f->frame.id != link.ids.reply()) continue;
      if (auto r = proto::decode_reply(f->frame)) return r;
    }
    if (link.local && link.local->closed()) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::nullopt;
}

std::string describe_rejection(const proto::Rejection& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "rejected (%s: %s; command 0x%02X, field %u, index %u)",
                proto::to_string(r.code), proto::describe(r.code), r.command, r.field, r.index);
  return buf;
}

}  // namespace

int run_submit(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  auto specs = common_options();
  specs.push_back({"job-id", "N", "job id 1..255 (default 1)"});
  specs.push_back({"no-start", "", "plan only; start later with 'gantryctl start --job N'"});
  specs.push_back({"quiet", "", "print only the outcome"});
  specs.push_back(config_option());
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl submit: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(
        "usage: gantryctl submit JOB.toml [--interface IF | --socket PATH] [--job-id N] "
        "[--no-start]\n\n"
        "Sends the job to gantryd over CAN (or its control socket), waits for its acceptance\n"
        "and plan, starts it and\n"
        "shows progress until it is done. Exit code: 0 completed, 1 rejected / refused / stopped,\n"
        "2 usage or input error, 3 fault, 4 no answer in time.",
        specs);
    return kExitOk;
  }
  if (args.positional().size() != 1) {
    err << "gantryctl submit: give exactly one job file (see --help)\n";
    return kExitUsage;
  }
  const std::string path = args.positional().front();
  std::ifstream f(path);
  if (!f) {
    err << "gantryctl submit: " << path << ": cannot open file\n";
    return kExitUsage;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  auto job = parse_job_file(ss.str(), path);
  if (!job) {
    err << "gantryctl submit: " << job.error().message << "\n";
    return kExitUsage;
  }
  auto names = machine_axis_names(args);
  if (!names) {
    err << "gantryctl submit: " << names.error().message << "\n";
    return kExitUsage;
  }
  Link link;
  if (int rc = open_link(args, link, err, "submit")) return rc;
  proto::EncodeOptions eo;
  eo.job_id = 1;
  if (auto id = args.get("job-id")) {
    const int v = std::atoi(id->c_str());
    if (v < 1 || v > 255) {
      err << "gantryctl submit: --job-id must be 1..255\n";
      return kExitUsage;
    }
    eo.job_id = static_cast<std::uint8_t>(v);
  }
  eo.start_when_planned = !args.has("no-start");
  eo.command_id = link.ids.command();
  // The frames do not say how many axes a via point has: with the configuration, a job for
  // another machine is refused here; without it, the daemon finds its POINT frames out of order.
  eo.axes = names.value().empty() ? 0 : static_cast<int>(names.value().size());
  auto frames = proto::encode_job(job.value(), eo);
  if (!frames) {
    err << "gantryctl submit: " << path << ": " << frames.error().message << "\n";
    return kExitUsage;
  }
  const bool quiet = args.has("quiet");
  if (!quiet)
    out << "job " << int(eo.job_id) << ": sending " << frames.value().size() << " frames\n";
  if (!send_all(link, frames.value(), err)) {
    return closed_by_daemon(link, err, "submit") ? kExitRefused : kExitTimeout;
  }

  // Answers, in order: ACCEPTED for BEGIN and COMMIT (or REJECTED), PLAN_RESULT, then PROGRESS
  // and DONE (or FAULT) when the job starts.
  const auto phase = std::chrono::duration<double>(link.timeout_s);
  auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(phase);
  bool committed = false, planned = false;
  double total_s = 0;
  for (;;) {
    auto r = next_reply(link, deadline);
    if (!r && closed_by_daemon(link, err, "submit")) return kExitRefused;
    if (!r) {
      err << "gantryctl submit: no answer from gantryd within " << link.timeout_s << " s ("
          << (planned     ? "while moving"
              : committed ? "waiting for the plan"
                          : "waiting for acceptance")
          << ")\n";
      return kExitTimeout;
    }
    if (auto* rej = std::get_if<proto::Rejected>(&*r)) {
      if (rej->job != eo.job_id && rej->job != 0) continue;
      err << "gantryctl submit: job " << int(eo.job_id) << " " << describe_rejection(*rej) << "\n";
      return kExitRefused;
    }
    if (auto* acc = std::get_if<proto::Accepted>(&*r)) {
      if (acc->job != eo.job_id) continue;
      if (acc->command == static_cast<std::uint8_t>(proto::CommandCode::kCommit)) {
        committed = true;
        if (!quiet)
          out << "job " << int(eo.job_id) << ": accepted (" << int(acc->info) << " ahead)\n";
      }
      continue;
    }
    if (auto* pr = std::get_if<proto::PlanResult>(&*r)) {
      if (pr->job != eo.job_id) continue;
      if (pr->result != proto::ProtocolError::kOk) {
        err << "gantryctl submit: job " << int(eo.job_id)
            << ": plan refused: " << proto::to_string(pr->result) << " ("
            << proto::describe(pr->result) << "; the daemon's log says why)\n";
        return kExitRefused;
      }
      planned = true;
      total_s = pr->total_time_ms / 1000.0;
      if (!quiet) {
        out << "job " << int(eo.job_id) << ": planned, total time " << total_s << " s"
            << (pr->budget_exhausted ? " (best plan within the budget)" : "") << "\n";
      }
      if (!eo.start_when_planned) return kExitOk;
      // Moving takes the planned time: wait that long plus the usual answer time.
      deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(phase) +
                 std::chrono::milliseconds(static_cast<long>(pr->total_time_ms) + 1000);
      continue;
    }
    if (auto* pg = std::get_if<proto::Progress>(&*r)) {
      if (pg->job == eo.job_id && !quiet) {
        out << "job " << int(eo.job_id) << ": " << int(pg->percent) << " % ("
            << pg->elapsed_ms / 1000.0 << " s)\n";
      }
      continue;
    }
    if (auto* d = std::get_if<proto::Done>(&*r)) {
      if (d->job != eo.job_id) continue;
      out << "job " << int(eo.job_id) << ": " << proto::to_string(d->outcome) << " after "
          << d->elapsed_ms / 1000.0 << " s (planned " << total_s << " s)\n";
      return d->outcome == proto::Outcome::kCompleted ? kExitOk
             : d->outcome == proto::Outcome::kFaulted ? kExitFault
                                                      : kExitRefused;
    }
    if (auto* fl = std::get_if<proto::Fault>(&*r)) {
      err << "gantryctl submit: fault: " << proto::to_string(fl->code) << " (axis "
          << (fl->axis == 0xFF ? std::string("-") : std::to_string(fl->axis)) << ", detail 0x"
          << std::hex << fl->detail << std::dec << ")\n";
      return kExitFault;
    }
  }
}

int run_control(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  const std::string cmd = argv[first - 1];
  auto specs = common_options();
  specs.push_back(
      {"job", "N",
       "the job (start: required; stop/abort/hold: default 0 = whatever moves; resume: default 0 "
       "= whatever is held)"});
  if (cmd == "status") specs.push_back(config_option());
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl " << cmd << ": " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    const std::string operand = cmd == "power" ? " on|off" : cmd == "override" ? " PERCENT" : "";
    out << format_help("usage: gantryctl " + cmd + operand +
                           " [--interface IF | --socket PATH] [--job N]\n\n"
                           "status: print the daemon's state. start: start a planned job.\n"
                           "stop: controlled stop. abort: controlled stop and drop every job.\n"
                           "reset: leave ErrorStop. power on|off: enable / disable the drives.\n"
                           "hold: bring the moving job to rest on its path, jerk-limited.\n"
                           "resume: continue the held job on its path at the override in force.\n"
                           "override PERCENT: feed override 0..150 for the moving job and later\n"
                           "ones, clamped to what each job's headroom allows (the answer says\n"
                           "the percent in force).",
                       specs);
    return kExitOk;
  }
  std::uint8_t job = 0;
  if (auto j = args.get("job")) {
    const int v = std::atoi(j->c_str());
    if (v < 0 || v > 255) {
      err << "gantryctl " << cmd << ": --job must be 0..255\n";
      return kExitUsage;
    }
    job = static_cast<std::uint8_t>(v);
  }
  auto names = machine_axis_names(args);
  if (!names) {
    err << "gantryctl " << cmd << ": " << names.error().message << "\n";
    return kExitUsage;
  }
  proto::Command c;
  if (cmd == "status") {
    c = proto::StatusRequest{};
  } else if (cmd == "start") {
    if (job == 0) {
      err << "gantryctl start: --job N is required\n";
      return kExitUsage;
    }
    c = proto::Start{job};
  } else if (cmd == "stop") {
    c = proto::Stop{job};
  } else if (cmd == "abort") {
    c = proto::Abort{job};
  } else if (cmd == "reset") {
    c = proto::Reset{};
  } else if (cmd == "power") {
    if (args.positional().size() != 1 ||
        (args.positional()[0] != "on" && args.positional()[0] != "off")) {
      err << "gantryctl power: give on or off\n";
      return kExitUsage;
    }
    c = proto::Power{args.positional()[0] == "on"};
  } else if (cmd == "hold") {
    c = proto::Hold{job};
  } else if (cmd == "resume") {
    c = proto::Resume{job};
  } else if (cmd == "override") {
    const auto& p = args.positional();
    char* end = nullptr;
    const long v = p.size() == 1 ? std::strtol(p[0].c_str(), &end, 10) : -1;
    if (p.size() != 1 || end == p[0].c_str() || *end != '\0' || v < 0 ||
        v > proto::kMaxOverridePercent) {
      err << "gantryctl override: give a percent 0..150\n";
      return kExitUsage;
    }
    c = proto::Override{static_cast<std::uint8_t>(v)};
  } else {
    err << "gantryctl: unknown command '" << cmd << "'\n";
    return kExitUsage;
  }
  Link link;
  if (int rc = open_link(args, link, err, cmd.c_str())) return rc;
  if (!send_all(link, {proto::encode_command(c, link.ids.command())}, err)) {
    return closed_by_daemon(link, err, cmd.c_str()) ? kExitRefused : kExitTimeout;
  }
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(link.timeout_s));
  const std::uint8_t byte = proto::command_byte(c);
  for (;;) {
    auto r = next_reply(link, deadline);
    if (!r && closed_by_daemon(link, err, cmd.c_str())) return kExitRefused;
    if (!r) {
      err << "gantryctl " << cmd << ": no answer from gantryd within " << link.timeout_s << " s\n";
      return kExitTimeout;
    }
    if (auto* s = std::get_if<proto::StatusReply>(&*r); s && cmd == "status") {
      std::string homed;
      for (int a = 0; a < proto::kMaxAxes; ++a) {
        if (s->homed & (1u << a)) {
          homed += (homed.empty() ? "" : ",") + axis_label(a, names.value());
        }
      }
      out << "state " << proto::to_string(s->state) << ", job " << int(s->job) << ", queued "
          << int(s->queued) << ", last error " << proto::to_string(s->last_error) << ", last fault "
          << (s->last_fault ? proto::to_string(static_cast<proto::FaultCode>(s->last_fault))
                            : "none")
          << ", override " << int(s->override_percent) << " %, homed "
          << (homed.empty() ? "none" : homed) << "\n";
      if (s->state == proto::StateCode::kWaitingForDrives) {
        // Byte 3 is then the axes whose drive is not configured (docs/job-protocol.md).
        out << "waiting for the drive of axis";
        for (int a = 0; a < 8; ++a) {
          if (s->queued & (1u << a)) out << " " << a;
        }
        out << " (not there yet, gone or booting): POWER is refused until it is configured\n";
      }
      return kExitOk;
    }
    if (auto* a = std::get_if<proto::Accepted>(&*r); a && a->command == byte) {
      if (cmd == "override") {
        out << cmd << ": accepted, " << int(a->info) << " % in force\n";
      } else {
        out << cmd << ": accepted\n";
      }
      return kExitOk;
    }
    if (auto* j = std::get_if<proto::Rejected>(&*r); j && j->command == byte) {
      err << "gantryctl " << cmd << ": " << describe_rejection(*j) << "\n";
      return kExitRefused;
    }
  }
}

int run_home(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  auto specs = common_options();
  specs.push_back({"wait", "S", "how long to wait for the end of the homing (default 300 s)"});
  specs.push_back(config_option());
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl home: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(
        "usage: gantryctl home [AXIS|all] [--interface IF | --socket PATH] [--wait S] "
        "[--config FILE]\n\n"
        "Homes one axis (its name, e.g. x, or its number 0..5), or every axis (all, the "
        "default), by its drive's own homing (CiA 402 "
        "mode 6, with the [axes.*] homing keys of gantryd's configuration), and waits until it "
        "is over: DONE (exit 0), refused (the drives must be enabled and at rest with no job "
        "planned), or FAULT homing_failed with the axis and the cause.",
        specs);
    return kExitOk;
  }
  std::uint8_t axis = proto::kAllAxes;
  auto names = machine_axis_names(args);
  if (!names) {
    err << "gantryctl home: " << names.error().message << "\n";
    return kExitUsage;
  }
  if (args.positional().size() > 1) {
    err << "gantryctl home: give one axis or all\n";
    return kExitUsage;
  }
  if (!args.positional().empty()) {
    const std::string& a = args.positional()[0];
    if (auto n = parse_axis(a, names.value())) {
      axis = static_cast<std::uint8_t>(*n);
    } else if (a != "all") {
      std::string known;
      const int count =
          names.value().empty() ? proto::kMaxAxes : static_cast<int>(names.value().size());
      for (int k = 0; k < count; ++k) known += axis_label(k, names.value()) + ", ";
      err << "gantryctl home: unknown axis '" << a << "' (" << known << "0.." << count - 1
          << " or all)\n";
      return kExitUsage;
    }
  }
  double wait_s = 300.0;
  if (auto w = args.get("wait")) {
    char* end = nullptr;
    wait_s = std::strtod(w->c_str(), &end);
    if (end == w->c_str() || *end != '\0' || !(wait_s > 0)) {
      err << "gantryctl home: --wait must be a positive number of seconds\n";
      return kExitUsage;
    }
  }
  Link link;
  if (int rc = open_link(args, link, err, "home")) return rc;
  const proto::Command c = proto::Home{axis};
  if (!send_all(link, {proto::encode_command(c, link.ids.command())}, err)) {
    return closed_by_daemon(link, err, "home") ? kExitRefused : kExitTimeout;
  }
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(wait_s));
  for (;;) {
    auto r = next_reply(link, deadline);
    if (!r && closed_by_daemon(link, err, "home")) return kExitRefused;
    if (!r) {
      err << "gantryctl home: no end of the homing within " << wait_s << " s\n";
      return kExitTimeout;
    }
    if (auto* j = std::get_if<proto::Rejected>(&*r); j && j->command == 0x52) {
      err << "gantryctl home: " << describe_rejection(*j) << "\n";
      return kExitRefused;
    }
    if (auto* a = std::get_if<proto::Accepted>(&*r); a && a->command == 0x52) {
      out << "home: accepted\n";
    } else if (auto* d = std::get_if<proto::Done>(&*r); d && d->job == 0) {
      out << "home: " << proto::to_string(d->outcome) << " after " << d->elapsed_ms / 1000.0
          << " s\n";
      return d->outcome == proto::Outcome::kCompleted ? kExitOk : kExitFault;
    } else if (auto* fl = std::get_if<proto::Fault>(&*r)) {
      err << "gantryctl home: fault: " << proto::to_string(fl->code) << " (axis "
          << (fl->axis == 0xFF ? std::string("-") : axis_label(fl->axis, names.value()))
          << ", detail " << fl->detail << "; the daemon log says why)\n";
      return kExitFault;
    }
  }
}

namespace {
// SIGINT / SIGTERM during a jog: the jog is ended with JOG 0 (its ramp to rest), not cut off.
std::atomic<bool> g_jog_interrupted{false};
extern "C" void on_jog_signal(int) { g_jog_interrupted.store(true); }

// What one gantryctl jog sends and follows to its end.
struct JogRequest {
  std::uint8_t axis = 0;
  std::string label;             // the axis's name, for the messages
  double velocity = 0.0;         // mm/s; by distance its magnitude only
  double for_s = -1.0;           // a velocity jog's length (else until a signal)
  std::int32_t distance_um = 0;  // by distance (JOG_DISTANCE) when not 0
};

// Sends the jog over `link` every 100 ms (the dead-man's refresh) and follows it to its DONE;
// the messages start with "gantryctl <who>: ". Returns the exit code.
int follow_jog(Link& link, const JogRequest& jog, const char* who, std::ostream& out,
               std::ostream& err) {
  const std::uint8_t axis = jog.axis;
  const std::string& a = jog.label;
  const double v = jog.velocity, for_s = jog.for_s;
  const std::int32_t distance_um = jog.distance_um;
  const bool by_distance = distance_um != 0;
  const std::uint8_t jog_command = by_distance ? 0x51 : 0x50;
  g_jog_interrupted.store(false);
  struct sigaction sa {};
  sa.sa_handler = on_jog_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  // By distance: the velocity's magnitude in JOG_DISTANCE's 0.1 mm/s, the sign the distance's.
  const auto velocity = by_distance
                            ? static_cast<std::int32_t>(std::lround(std::fabs(v) * 10.0)) *
                                  proto::kJogDistanceVelocityStep * (distance_um < 0 ? -1 : 1)
                            : static_cast<std::int32_t>(std::lround(v * 100.0));
  auto send_jog = [&](std::int32_t vel) {
    // JOG 0 is always the JOG frame: it lets go of a jog of either kind.
    const proto::Jog j{axis, vel, vel == 0 ? 0 : distance_um};
    return send_all(link, {proto::encode_command(j, link.ids.command())}, err);
  };
  const auto started = Clock::now();
  const auto refresh = std::chrono::milliseconds(100);
  auto next_send = started;
  bool accepted = false, ending = false;
  Clock::time_point end_deadline{};
  int rc = kExitTimeout;
  for (;;) {
    const auto now = Clock::now();
    const bool over = g_jog_interrupted.load() ||
                      (for_s > 0 && now - started >= std::chrono::duration<double>(for_s));
    if (over && !ending) {
      // JOG 0: the ramp to rest; its DONE says where it ended.
      ending = true;
      end_deadline = now + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(link.timeout_s));
      if (!send_jog(0)) break;
    } else if (!ending && now >= next_send) {
      if (!send_jog(velocity)) break;
      next_send = now + refresh;
    }
    if (ending && now > end_deadline) {
      err << "gantryctl " << who << ": no end of the jog within " << link.timeout_s << " s\n";
      break;
    }
    if (!accepted && !ending && now - started > std::chrono::duration<double>(link.timeout_s)) {
      err << "gantryctl " << who << ": no answer from gantryd within " << link.timeout_s << " s\n";
      break;
    }
    auto r = next_reply(link, Clock::now() + std::chrono::milliseconds(10));
    if (!r) {
      if (closed_by_daemon(link, err, who)) {
        rc = kExitRefused;
        break;
      }
      continue;
    }
    if (auto* j = std::get_if<proto::Rejected>(&*r);
        j && j->command == jog_command && (!accepted || !by_distance)) {
      err << "gantryctl " << who << ": " << describe_rejection(*j) << "\n";
      if (by_distance && j->code == proto::ProtocolError::kOutsideSoftLimits && j->field == 2) {
        err << "gantryctl " << who << ": " << a << " by " << distance_um * 1e-3
            << " mm would end beyond its soft limit (min_mm / max_mm)\n";
      }
      rc = kExitRefused;
      break;
    }
    if (auto* ac = std::get_if<proto::Accepted>(&*r);
        ac && ac->command == jog_command && !accepted) {
      accepted = true;
      if (by_distance) {
        out << "jog: " << a << " by " << distance_um * 1e-3 << " mm at up to "
            << std::abs(velocity) * 0.01 << " mm/s: accepted\n";
      } else {
        out << "jog: " << a << " at " << v << " mm/s: accepted\n";
      }
      if (velocity == 0) {
        rc = kExitOk;
        break;
      }
    } else if (auto* d = std::get_if<proto::Done>(&*r)) {
      const auto ended = proto::jog_ended(*d);
      if (!ended || ended->axis != axis) continue;
      out << "jog: " << a << " " << proto::to_string(ended->why) << " after "
          << d->elapsed_ms / 1000.0 << " s\n";
      // A stopped jog stays latched until a JOG 0: the refreshes still on their way are refused,
      // and the next gantryctl jog may start.
      if (ended->why != proto::JogEnd::kAtRest) send_jog(0);
      // By distance: only the target is what was asked (JOG 0 from Ctrl-C stopped it short).
      const bool as_asked = by_distance ? ended->why == proto::JogEnd::kDistanceReached
                                        : ended->why == proto::JogEnd::kAtRest ||
                                              ended->why == proto::JogEnd::kSoftLimit;
      rc = as_asked ? kExitOk : (ended->why == proto::JogEnd::kFault ? kExitFault : kExitRefused);
      break;
    } else if (auto* fl = std::get_if<proto::Fault>(&*r)) {
      err << "gantryctl " << who << ": fault: " << proto::to_string(fl->code)
          << " (the daemon log says why)\n";
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return rc;
}

}  // namespace

int run_jog(int argc, char** argv, int first, std::ostream& out, std::ostream& err) {
  auto specs = common_options();
  specs.push_back({"for", "S", "end the jog after S seconds (default: until Ctrl-C / SIGTERM)"});
  specs.push_back(
      {"distance", "MM", "move by MM (signed) at up to |VELOCITY| and stop there (JOG_DISTANCE)"});
  specs.push_back(config_option());
  auto given = Arguments::parse(specs, argc, argv, first);
  if (!given) {
    err << "gantryctl jog: " << given.error().message << "\n";
    return kExitUsage;
  }
  const Arguments& args = given.value();
  if (args.has("help")) {
    out << format_help(
        "usage: gantryctl jog AXIS VELOCITY [--for S | --distance MM] "
        "[--interface IF | --socket PATH] [--config FILE]\n\n"
        "Jogs one axis (its name, e.g. x, or its number 0..5) at VELOCITY mm/s (signed) while "
        "it runs (MC_Jog): it sends JOG every "
        "100 ms, which keeps gantryd's dead-man ([jog] deadman_ms) from stopping the axis. "
        "Ctrl-C, SIGTERM or the end of --for send JOG 0: the axis ramps to rest, jerk-limited. "
        "The axis stops by itself at its soft limit. Prints how the jog ended (at rest, "
        "stopped by the dead-man, by STOP, at the soft limit, by a fault), and after a stop "
        "sends JOG 0, which gantryd needs before it starts another jog; exit 0 when it came "
        "to rest as asked or at the soft limit. Refused unless the drives are enabled and at "
        "rest with no job planned or queued, above the axis's machine velocity, outside the "
        "soft limits, and for an axis with require_homing that is not homed. With --distance "
        "the axis makes one jerk-limited move by MM (its sign gives the direction, VELOCITY's "
        "is ignored) at up to |VELOCITY| (in 0.1 mm/s) and stops exactly there: JOG_DISTANCE "
        "is sent every 100 ms until the move reports its end (the dead-man stops it short "
        "otherwise); Ctrl-C or SIGTERM sends JOG 0, which ramps it to rest short of the "
        "target. Refused, not shortened, when the target lies beyond a soft limit; exit 0 "
        "when it reached the target.",
        specs);
    return kExitOk;
  }
  if (args.positional().size() != 2) {
    err << "gantryctl jog: give the axis (e.g. x) and the velocity in mm/s\n";
    return kExitUsage;
  }
  auto names = machine_axis_names(args);
  if (!names) {
    err << "gantryctl jog: " << names.error().message << "\n";
    return kExitUsage;
  }
  const auto n = parse_axis(args.positional()[0], names.value());
  if (!n) {
    err << "gantryctl jog: unknown axis '" << args.positional()[0] << "'\n";
    return kExitUsage;
  }
  const auto axis = static_cast<std::uint8_t>(*n);
  const std::string a = axis_label(axis, names.value());
  const std::string& vtext = args.positional()[1];
  char* end = nullptr;
  const double v = std::strtod(vtext.c_str(), &end);
  if (end == vtext.c_str() || *end != '\0' || !std::isfinite(v) ||
      std::fabs(v) * 100.0 > proto::kMaxJogVelocity) {
    err << "gantryctl jog: the velocity must be a number of mm/s within +-10000\n";
    return kExitUsage;
  }
  double for_s = -1.0;
  if (auto w = args.get("for")) {
    for_s = std::strtod(w->c_str(), &end);
    if (end == w->c_str() || *end != '\0' || !(for_s > 0)) {
      err << "gantryctl jog: --for must be a positive number of seconds\n";
      return kExitUsage;
    }
  }
  std::int32_t distance_um = 0;
  if (auto w = args.get("distance")) {
    const double mm = std::strtod(w->c_str(), &end);
    if (for_s > 0) {
      err << "gantryctl jog: --distance and --for exclude each other\n";
      return kExitUsage;
    }
    if (end == w->c_str() || *end != '\0') {
      err << "gantryctl jog: " << jog_distance_problem(std::nan(""), v, "") << "\n";
      return kExitUsage;
    }
    if (const std::string problem = jog_distance_problem(mm, v, "with --distance the velocity");
        !problem.empty()) {
      err << "gantryctl jog: " << problem << "\n";
      return kExitUsage;
    }
    distance_um = static_cast<std::int32_t>(std::lround(mm * 1000.0));
  }
  Link link;
  if (int rc = open_link(args, link, err, "jog")) return rc;
  return follow_jog(link, {axis, a, v, for_s, distance_um}, "jog", out, err);
}

std::string jog_distance_problem(double distance_mm, double velocity_mm_s,
                                 const char* velocity_what) {
  if (!std::isfinite(distance_mm) || std::fabs(distance_mm) > 2.0e6 ||
      std::lround(distance_mm * 1000.0) == 0) {
    return "--distance must be a number of mm other than 0, within +-2000000 (1 um steps)";
  }
  if (!std::isfinite(velocity_mm_s) || std::lround(std::fabs(velocity_mm_s) * 10.0) == 0 ||
      std::fabs(velocity_mm_s) * 10.0 > 65535.0) {
    return std::string(velocity_what) + " must lie within 0.1 and 6553.5 mm/s";
  }
  return {};
}

int jog_by_distance(const std::string& socket, double timeout_s, int axis, const std::string& label,
                    double distance_mm, double velocity_mm_s, const char* who, std::ostream& out,
                    std::ostream& err) {
  Link link;
  link.timeout_s = timeout_s;
  auto c = ControlClient::connect(socket, link.ids.reply());
  if (!c) {
    err << "gantryctl " << who << ": " << c.error().message << "\n";
    return kExitUsage;
  }
  link.local = c.value().get();
  link.bus = std::move(c).value();
  const JogRequest jog{static_cast<std::uint8_t>(axis), label, velocity_mm_s, -1.0,
                       static_cast<std::int32_t>(std::lround(distance_mm * 1000.0))};
  return follow_jog(link, jog, who, out, err);
}

}  // namespace gantry::cli
