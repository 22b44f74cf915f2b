// gantry-sim: simulated CiA 402 drives on a SocketCAN interface.
//
// The imperative shell around gantry_sim: it owns the bus, the monotonic clock, the control
// channel (stdin lines and an optional Unix datagram socket) and the signal handling. Every
// protocol decision is in the library.

#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "control_socket.hpp"
#include "gantry/sim/eds_export.hpp"
#include "gantry/sim/network.hpp"
#include "gantry/sim/power_schedule.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"

namespace {

using gantry::can::FrameVector;
using gantry::sim::DriveConfig;
using gantry::sim::Network;

volatile sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

constexpr const char* kUsage = R"(usage: gantry-sim --interface IFACE [options]

Simulates CiA 402 drives (CSP) on a CAN interface: NMT slave, SDO server, PDOs as mapped by the
master, heartbeat, EMCY, an axis model with a structural mode, fault injection.

options:
  --interface IFACE        SocketCAN interface, e.g. vcan0 (required)
  (the axis options below take one value for all nodes, or a list with one per node: 15,12,20)
  --nodes LIST             node ids, comma separated (default 1,2,3)
  --record PATH            write every received setpoint as CSV to PATH on exit
  --record-capacity N      setpoints kept per node (default 1048576)
  --counts-per-mm X        drive units per mm (default 1000)
  --loop-order 1|2         position loop order (default 2)
  --bandwidth-hz X         position loop bandwidth (default 20)
  --loop-damping X         damping ratio of the 2nd order loop (default 0.9)
  --mode-hz X              structural mode frequency (default 15)
  --mode-damping X         structural mode damping ratio (default 0.02)
  --quick-stop-decel X     quick stop deceleration, mm/s^2 (default 2000)
  --substep-us N           integration step, microseconds (default 100)
  --initial-position-mm X  where every axis stands at power on (default 0)
  homing (mode 6; positions in mm, in the axis's power-on coordinate):
  --negative-limit-mm X    negative limit switch, active at and below X (default -1000)
  --positive-limit-mm X    positive limit switch, active at and above X (default 1000)
  --home-switch-mm X       the home switch's edge (default 0)
  --index-pitch-mm X       one index pulse every X mm, 0 = none (default 5)
  --index-phase-mm X       where an index pulse sits (default 0)
  --device-name TEXT       0x1008 of every node (default "gantry-sim CiA 402 drive")
  --control PATH           also accept control commands on a Unix datagram socket at PATH
                           (mode 0600; only root and gantry-sim's own user are answered)
  --receive-buffer BYTES   socket receive buffer (SO_RCVBUFFORCE when permitted, else SO_RCVBUF,
                           which the kernel caps): room for bursts that a real bus, at its bit
                           rate, never delivers at once (a released vcan queue does)
  --reset-comm-after-heartbeat-loss
                           quirk of some drives: after losing the master's heartbeat, accept a
                           fault reset only after an NMT reset communication
  --late NODE:SECONDS      power NODE on SECONDS after the start (boot-up frame then); repeatable
  --absent NODE            never power NODE on (it never answers); repeatable
  --vanish NODE:AT[:FOR]   cut NODE's power AT seconds after the start and power it on again FOR
                           seconds later, a cold start with its defaults (without FOR: for
                           good); repeatable
  --export-eds FILE        write the object dictionary of a drive (the first of --nodes, with
                           --device-name) as an EDS (CiA 306) to FILE, "-" for stdout, and exit;
                           needs no --interface
  --quiet                  no log lines on stderr except errors
  --help                   this text

control commands (one per line on stdin, or one per datagram on --control; replies go to stdout
or back to the datagram's sender):
  status | help
  <node|all> silent on|off       send no frames at all
  <node|all> heartbeat on|off    stop / resume heartbeats only
  <node|all> tpdo on|off         drop / resume TPDOs
  <node|all> sdo-delay MS        hold every SDO reply back MS milliseconds (0 = off)
  <node|all> sdo-abort CODE|off  answer every SDO request with abort CODE
  <node|all> fault [CODE]        raise a drive fault with EMCY CODE (default 0x1000)
  <node|all> slip MM_PER_S       while enabled, the measured position drifts at MM_PER_S from
                                 where the drive holds the axis (a slipping end of a gantry
                                 beam: a skew); 0 stops it, what drifted stays
  <node|all> clear               end every injected misbehaviour
  <node|all> power on|off        cut the supply (silent, deaf) / power on again (cold start:
                                 defaults, boot-up frame)

SIGINT / SIGTERM: write the record and exit 0.
exit status: 0 done, 1 run-time error (interface, record file), 2 bad command line.
)";

struct Options {
  std::string interface;
  std::vector<std::uint8_t> nodes{1, 2, 3};
  std::string record_path;
  std::string control_path;
  std::size_t record_capacity = 1u << 20;
  int receive_buffer = 0;                           // bytes; 0 = the kernel default
  DriveConfig drive;                                // common to every node
  std::vector<gantry::sim::AxisParams> axes;        // per node, in the order of `nodes`
  std::vector<gantry::sim::HomingSensors> sensors;  // per node, likewise
  bool quiet = false;
  std::string export_eds;  // --export-eds FILE
  // --late, --absent, --vanish (option, value), applied once the nodes are known.
  std::vector<std::pair<std::string, std::string>> power;
};

// An axis option takes one value for every node or a comma-separated list, one per node (the
// three axes of a gantry seldom have the same dynamics).
struct AxisOption {
  const char* name;
  double lo, hi;
  double gantry::sim::AxisParams::*field;
  std::vector<double> values;
  double gantry::sim::HomingSensors::*sensor = nullptr;  // instead of field: a homing sensor
};

bool parse_double(const std::string& s, double lo, double hi, double* out) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || errno != 0 || !std::isfinite(v) || v < lo ||
      v > hi) {
    return false;
  }
  *out = v;
  return true;
}

bool parse_long(const std::string& s, long lo, long hi, long* out) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || end != s.c_str() + s.size() || errno != 0 || v < lo || v > hi) return false;
  *out = v;
  return true;
}

AxisOption* find_axis_option(std::vector<AxisOption>& options, const std::string& name) {
  for (AxisOption& o : options) {
    if (name == o.name) return &o;
  }
  return nullptr;
}

std::string range_text(const AxisOption& o) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "a number in %g..%g", o.lo, o.hi);
  return buf;
}

// Returns 0 to run, 1 when --help was printed, 2 on a bad command line (message printed).
int parse_options(int argc, char** argv, Options* o) {
  auto fail = [](const std::string& msg) {
    std::fprintf(stderr, "gantry-sim: %s (see --help)\n", msg.c_str());
    return 2;
  };
  using gantry::sim::AxisParams;
  using gantry::sim::HomingSensors;
  // field and sensor both nullptr: the loop order, an integer.
  std::vector<AxisOption> axis_options = {
      {"--counts-per-mm", 1e-6, 1e9, &AxisParams::counts_per_mm, {}},
      {"--loop-order", 1, 2, nullptr, {}},
      {"--bandwidth-hz", 0.01, 2000, &AxisParams::bandwidth_hz, {}},
      {"--loop-damping", 0.01, 10, &AxisParams::loop_damping, {}},
      {"--mode-hz", 0.01, 2000, &AxisParams::mode_hz, {}},
      {"--mode-damping", 0, 10, &AxisParams::mode_damping, {}},
      {"--quick-stop-decel", 1e-3, 1e7, &AxisParams::quick_stop_decel_mm_s2, {}},
      {"--initial-position-mm", -1e6, 1e6, &AxisParams::initial_position_mm, {}},
      {"--negative-limit-mm", -1e6, 1e6, nullptr, {}, &HomingSensors::negative_limit_mm},
      {"--positive-limit-mm", -1e6, 1e6, nullptr, {}, &HomingSensors::positive_limit_mm},
      {"--home-switch-mm", -1e6, 1e6, nullptr, {}, &HomingSensors::home_switch_mm},
      {"--index-pitch-mm", 0, 1e6, nullptr, {}, &HomingSensors::index_pitch_mm},
      {"--index-phase-mm", -1e6, 1e6, nullptr, {}, &HomingSensors::index_phase_mm},
  };
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    std::string value;
    bool has_value = false;
    if (const auto eq = arg.find('='); arg.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
      has_value = true;
    }
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 1;
    }
    if (arg == "--quiet") {
      o->quiet = true;
      continue;
    }
    if (arg == "--reset-comm-after-heartbeat-loss") {
      o->drive.reset_comm_needed_after_heartbeat_loss = true;
      continue;
    }
    static const char* const kWithValue[] = {"--interface",
                                             "--nodes",
                                             "--record",
                                             "--record-capacity",
                                             "--counts-per-mm",
                                             "--loop-order",
                                             "--bandwidth-hz",
                                             "--loop-damping",
                                             "--mode-hz",
                                             "--mode-damping",
                                             "--quick-stop-decel",
                                             "--substep-us",
                                             "--initial-position-mm",
                                             "--negative-limit-mm",
                                             "--positive-limit-mm",
                                             "--home-switch-mm",
                                             "--index-pitch-mm",
                                             "--index-phase-mm",
                                             "--device-name",
                                             "--control",
                                             "--receive-buffer",
                                             "--export-eds",
                                             "--late",
                                             "--absent",
                                             "--vanish"};
    bool known = false;
    for (const char* k : kWithValue) known = known || arg == k;
    if (!known) return fail("unknown option '" + arg + "'");
    if (!has_value) {
      if (i + 1 >= argc) return fail(arg + " needs a value");
      value = argv[++i];
    }
    double d = 0;
    long l = 0;
    auto& axis = o->drive.axis;
    if (arg == "--interface") {
      if (value.empty()) return fail("--interface needs a name");
      o->interface = value;
    } else if (arg == "--nodes") {
      auto nodes = gantry::sim::parse_node_list(value);
      if (!nodes) return fail("--nodes: " + nodes.error().message);
      o->nodes = std::move(nodes).value();
    } else if (arg == "--record") {
      if (value.empty()) return fail("--record needs a path");
      o->record_path = value;
    } else if (arg == "--export-eds") {
      if (value.empty()) return fail("--export-eds needs a file name (or - for stdout)");
      o->export_eds = value;
    } else if (arg == "--control") {
      if (value.empty() || value.size() >= sizeof(sockaddr_un::sun_path)) {
        return fail("--control needs a socket path shorter than 108 bytes");
      }
      o->control_path = value;
    } else if (arg == "--receive-buffer") {
      if (!parse_long(value, 1024, 1L << 30, &l)) return fail("--receive-buffer: 1024..1073741824");
      o->receive_buffer = static_cast<int>(l);
    } else if (arg == "--record-capacity") {
      if (!parse_long(value, 0, 1L << 28, &l)) return fail("--record-capacity: 0..268435456");
      o->record_capacity = static_cast<std::size_t>(l);
    } else if (AxisOption* ao = find_axis_option(axis_options, arg)) {
      ao->values.clear();
      std::size_t start = 0;
      for (;;) {
        const std::size_t comma = value.find(',', start);
        const std::string item = value.substr(start, comma - start);
        if (!parse_double(item, ao->lo, ao->hi, &d) || (ao->field == nullptr && d != 1 && d != 2)) {
          return fail(arg + ": '" + item + "' is not " +
                      (ao->field == nullptr ? std::string("1 or 2") : range_text(*ao)));
        }
        ao->values.push_back(d);
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
    } else if (arg == "--substep-us") {
      if (!parse_long(value, 1, 10000, &l)) return fail("--substep-us: 1..10000");
      axis.substep_ns = l * 1000;
    } else if (arg == "--device-name") {
      o->drive.device_name = value;
    } else if (arg == "--late" || arg == "--absent" || arg == "--vanish") {
      o->power.emplace_back(arg, value);
    }
  }
  if (o->interface.empty() && o->export_eds.empty()) return fail("--interface is required");
  o->axes.assign(o->nodes.size(), o->drive.axis);
  o->sensors.assign(o->nodes.size(), o->drive.sensors);
  for (const AxisOption& ao : axis_options) {
    if (ao.values.empty()) continue;
    if (ao.values.size() != 1 && ao.values.size() != o->nodes.size()) {
      return fail(std::string(ao.name) + ": " + std::to_string(ao.values.size()) + " values for " +
                  std::to_string(o->nodes.size()) + " nodes (give 1 or one each)");
    }
    for (std::size_t i = 0; i < o->axes.size(); ++i) {
      const double v = ao.values.size() == 1 ? ao.values[0] : ao.values[i];
      if (ao.sensor != nullptr) {
        o->sensors[i].*ao.sensor = v;
      } else if (ao.field == nullptr) {
        o->axes[i].loop_order = static_cast<int>(v);
      } else {
        o->axes[i].*ao.field = v;
      }
    }
  }
  for (const AxisParams& a : o->axes) {
    // The model's steps must resolve the fastest dynamics it integrates.
    const double fastest = std::max(a.bandwidth_hz, a.mode_hz);
    if (fastest * static_cast<double>(a.substep_ns) * 1e-9 > 0.05) {
      return fail("--substep-us too long for the bandwidth / mode frequency (< 1/20 period)");
    }
  }
  return 0;
}

// The control channel: lines on stdin, datagrams on an optional Unix socket (control_socket.hpp:
// mode 0600, senders checked, only its own socket removed).
class ControlChannel {
 public:
  gantry::Status open_socket(const std::string& path) {
    auto opened = gantry::sim::ControlSocket::open(path);
    if (!opened) return opened.status();
    socket_ = std::move(opened).value();
    return gantry::Status::ok();
  }

  int socket_fd() const { return socket_ ? socket_->fd() : -1; }
  int stdin_fd() const { return stdin_open_ ? STDIN_FILENO : -1; }

  // Reads what stdin has and runs each complete line.
  void read_stdin(Network& net, std::int64_t now, FrameVector& out) {
    char buf[512];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof(buf));
    if (n <= 0) {
      if (n == 0 || (errno != EAGAIN && errno != EINTR)) stdin_open_ = false;  // EOF: stop polling
      return;
    }
    line_.append(buf, static_cast<std::size_t>(n));
    for (std::size_t nl; (nl = line_.find('\n')) != std::string::npos;) {
      const std::string line = line_.substr(0, nl);
      line_.erase(0, nl + 1);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::string reply = gantry::sim::run_control_command(net, line, now, out);
      std::printf("%s\n", reply.c_str());
      std::fflush(stdout);
    }
    if (line_.size() > 4096) line_.clear();  // no sane command is that long
  }

  void read_socket(Network& net, std::int64_t now, FrameVector& out) {
    std::string refusal;
    while (auto d = socket_->receive(&refusal)) {
      socket_->reply(*d, gantry::sim::run_control_command(net, d->text, now, out));
    }
    if (!refusal.empty()) std::fprintf(stderr, "gantry-sim: control socket: %s\n", refusal.c_str());
  }

 private:
  std::unique_ptr<gantry::sim::ControlSocket> socket_;
  bool stdin_open_ = true;
  std::string line_;
};

// --export-eds: the dictionary of the first node as an EDS; 0, or 1 if the file cannot be written.
int export_eds(const Options& opt) {
  DriveConfig config = opt.drive;
  config.node_id = opt.nodes.front();
  config.record_capacity = 0;
  const gantry::sim::Drive drive(config);
  const std::string text = gantry::sim::export_eds(drive, config);
  if (opt.export_eds == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return std::fflush(stdout) == 0 ? 0 : 1;
  }
  std::FILE* f = std::fopen(opt.export_eds.c_str(), "w");
  const bool ok = f && std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (f && std::fclose(f) != 0) return 1;
  if (!ok) {
    std::fprintf(stderr, "gantry-sim: --export-eds %s: %s\n", opt.export_eds.c_str(),
                 std::strerror(errno));
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (const int rc = parse_options(argc, argv, &opt); rc != 0) return rc == 1 ? 0 : rc;
  if (!opt.export_eds.empty()) return export_eds(opt);

  // Signals are blocked except inside ppoll, so a SIGTERM cannot slip in between the check of
  // g_stop and the wait.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // A reader of stdout that went away must not kill the simulator mid-run.
  signal(SIGPIPE, SIG_IGN);
  sigset_t blocked, wait_mask;
  sigemptyset(&blocked);
  sigaddset(&blocked, SIGINT);
  sigaddset(&blocked, SIGTERM);
  sigprocmask(SIG_BLOCK, &blocked, &wait_mask);
  sigdelset(&wait_mask, SIGINT);
  sigdelset(&wait_mask, SIGTERM);

  auto opened = gantry::can::SocketCanBus::open(opt.interface);
  if (!opened) {
    std::fprintf(stderr, "gantry-sim: %s\n", opened.error().message.c_str());
    return 1;
  }
  std::unique_ptr<gantry::can::SocketCanBus> bus = std::move(opened).value();
  if (opt.receive_buffer > 0) {
    // FORCE lifts the net.core.rmem_max cap (CAP_NET_ADMIN); without it the capped size will do.
    if (::setsockopt(bus->fd(), SOL_SOCKET, SO_RCVBUFFORCE, &opt.receive_buffer,
                     sizeof opt.receive_buffer) != 0 &&
        ::setsockopt(bus->fd(), SOL_SOCKET, SO_RCVBUF, &opt.receive_buffer,
                     sizeof opt.receive_buffer) != 0) {
      std::fprintf(stderr, "gantry-sim: --receive-buffer: %s\n", std::strerror(errno));
      return 1;
    }
  }

  ControlChannel control;
  if (!opt.control_path.empty()) {
    const gantry::Status socket = control.open_socket(opt.control_path);
    if (!socket) {
      std::fprintf(stderr, "gantry-sim: %s\n", socket.message().c_str());
      return 1;
    }
  }
  if (opt.record_path.size()) {
    // Fail now rather than after a long run: the record must be writable.
    const gantry::Status writable = gantry::sim::write_csv({}, opt.record_path);
    if (!writable) {
      std::fprintf(stderr, "gantry-sim: --record: %s\n", writable.message().c_str());
      return 1;
    }
  }

  std::vector<DriveConfig> configs;
  for (std::size_t i = 0; i < opt.nodes.size(); ++i) {
    const std::uint8_t id = opt.nodes[i];
    DriveConfig c = opt.drive;
    c.node_id = id;
    c.axis = opt.axes[i];
    c.sensors = opt.sensors[i];
    c.record_capacity = opt.record_capacity;
    configs.push_back(c);
  }
  for (const auto& [option, value] : opt.power) {
    const gantry::Status applied = gantry::sim::apply_power_option(option, value, &configs);
    if (!applied) {
      std::fprintf(stderr, "gantry-sim: %s (see --help)\n", applied.message().c_str());
      return 2;
    }
  }
  Network net(configs);
  FrameVector out;
  out.frames.reserve(256);
  std::uint64_t dropped = 0, bus_events = 0;
  auto send_all = [&]() {
    for (const auto& f : out.frames) {
      if (bus->send(f) == gantry::can::SendResult::kDropped) ++dropped;
    }
    out.frames.clear();
    bus->flush();
  };

  if (!opt.quiet) {
    std::string ids;
    for (std::uint8_t id : opt.nodes) ids += (ids.empty() ? "" : ",") + std::to_string(id);
    std::fprintf(stderr, "gantry-sim: nodes %s on %s%s%s\n", ids.c_str(), opt.interface.c_str(),
                 opt.control_path.empty() ? "" : ", control socket ", opt.control_path.c_str());
  }
  std::int64_t last = monotonic_ns();
  net.start(last, out);
  send_all();

  while (!g_stop) {
    pollfd fds[3];
    nfds_t nfds = 0;
    fds[nfds++] = {bus->fd(), static_cast<short>(POLLIN | (bus->tx_queue_size() ? POLLOUT : 0)), 0};
    if (control.stdin_fd() >= 0) fds[nfds++] = {control.stdin_fd(), POLLIN, 0};
    if (control.socket_fd() >= 0) fds[nfds++] = {control.socket_fd(), POLLIN, 0};
    // Sleep until a frame, a command or the drives' next timer, at most 100 ms. Waking only when
    // needed matters under user-mode Linux, where every syscall is expensive and a busy simulator
    // would take the CPU from the master it is meant to test.
    const std::int64_t wait_ns =
        std::clamp<std::int64_t>(net.next_deadline_ns() - monotonic_ns(), 0, 100'000'000);
    const timespec timeout{static_cast<time_t>(wait_ns / 1'000'000'000),
                           static_cast<long>(wait_ns % 1'000'000'000)};
    const int rc = ::ppoll(fds, nfds, &timeout, &wait_mask);
    if (rc < 0 && errno != EINTR) {
      std::fprintf(stderr, "gantry-sim: poll: %s\n", std::strerror(errno));
      break;
    }
    const std::int64_t now = std::max(last, monotonic_ns());
    while (auto rf = bus->receive()) {
      // The kernel's receive stamp is the better SYNC time; the drives' clock must not go back.
      std::int64_t t = rf->timestamp_ns > 0 ? rf->timestamp_ns : now;
      t = std::min(std::max(t, last), now);
      last = t;
      net.handle(rf->frame, t, out);
    }
    while (auto ev = bus->poll_event()) {
      ++bus_events;
      if (!opt.quiet)
        std::fprintf(stderr, "gantry-sim: bus event %d\n", static_cast<int>(ev->kind));
    }
    net.advance(now, out);
    last = now;
    for (nfds_t i = 1; i < nfds; ++i) {
      if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      if (fds[i].fd == control.stdin_fd())
        control.read_stdin(net, now, out);
      else if (fds[i].fd == control.socket_fd())
        control.read_socket(net, now, out);
    }
    send_all();
  }

  int status = 0;
  const auto record = net.merged_record();
  if (!opt.record_path.empty()) {
    const gantry::Status written = gantry::sim::write_csv(record, opt.record_path);
    if (!written) {
      std::fprintf(stderr, "gantry-sim: %s\n", written.message().c_str());
      status = 1;
    }
  }
  if (!opt.quiet) {
    std::uint64_t overflow = 0;
    for (const auto& d : net.drives()) overflow += d->record().overflow();
    const auto c = bus->counters();
    std::fprintf(stderr,
                 "gantry-sim: %zu setpoints recorded%s%s (%llu not kept: capacity), %llu frames "
                 "sent, %llu received, %llu dropped, %llu lost on receive, %llu bus events\n",
                 record.size(), opt.record_path.empty() ? "" : " to ", opt.record_path.c_str(),
                 static_cast<unsigned long long>(overflow), static_cast<unsigned long long>(c.sent),
                 static_cast<unsigned long long>(c.received),
                 static_cast<unsigned long long>(dropped),
                 static_cast<unsigned long long>(c.rx_overflow),
                 static_cast<unsigned long long>(bus_events));
  }
  return status;
}
