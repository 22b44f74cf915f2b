#include "app.hpp"

#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "can/inprocess_bus.hpp"
#include "config/config.hpp"
#include "config/file_permissions.hpp"
#include "gantry/csv.hpp"
#include "gantry/job_file.hpp"
#include "gantry/sampling.hpp"
#include "motion/controlled_stop.hpp"
#include "protocol/machine_envelope.hpp"
#include "runtime/controller.hpp"
#include "runtime/cycle_loop.hpp"
#include "runtime/embedded_sim.hpp"
#include "runtime/rt_thread.hpp"
#include "runtime/streamer.hpp"
#include "socketcan/socketcan_bus.hpp"

namespace gantry::gantryd {

namespace {

using namespace gantry::runtime;
namespace cfg = gantry::daemon::config;
namespace proto = gantry::daemon::protocol;

constexpr std::uint8_t kFileJobId = 1;

std::optional<std::string> read_file(const std::string& path, std::string& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return path + ": cannot open file";
  std::ostringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return std::nullopt;
}

canopen::MasterConfig master_config(const cfg::Config& c) {
  canopen::MasterConfig mc;
  mc.node_id = c.master_node_id;
  mc.cycle_period_us = c.cycle_period_us;
  mc.heartbeat_period_ms = c.master_heartbeat_ms;
  // Three missed heartbeats of a drive count as loss.
  mc.drive_heartbeat_timeout_ns = std::int64_t{c.drive_producer_heartbeat_ms} * 3'000'000;
  mc.max_missed_tpdo = c.tpdo_silence_cycles;
  for (int a = 0; a < static_cast<int>(c.axes.size()); ++a) {
    canopen::DriveSetup d;
    d.node_id = c.axes[a].node_id;
    d.master_node_id = c.master_node_id;
    d.cycle_period_us = c.cycle_period_us;
    d.master_heartbeat_timeout_ms = c.drive_consumer_heartbeat_ms;
    d.producer_heartbeat_ms = c.drive_producer_heartbeat_ms;
    d.following_error_window = c.following_error_counts(a);
    mc.drives.push_back(d);
  }
  return mc;
}

std::vector<sim::DriveConfig> sim_drives(const cfg::Config& c) {
  std::vector<sim::DriveConfig> v;
  for (const auto& a : c.axes) {
    sim::DriveConfig d;
    d.node_id = a.node_id;
    d.axis.counts_per_mm = a.scale.counts_per_mm;
    // The simulated axis starts where the drive's counts read zero.
    d.axis.initial_position_mm = 0.0;
    v.push_back(d);
  }
  return v;
}

// Planned vs executed, one row per cycle of the job: what the drives were told and what they did.
void write_record(const std::string& dir, const Trajectory& plan, double period,
                  std::int64_t start_ns, EmbeddedSim& sim, const cfg::Config& c,
                  spdlog::logger& log) {
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/run.csv";
  std::ofstream f(path);
  const int axes = static_cast<int>(c.axes.size());
  f << "t";
  for (int a = 0; a < axes; ++a) {
    const std::string n = c.axes[a].name;
    f << "," << n << "_planned," << n << "_target," << n << "_actual," << n << "_planned_jerk";
  }
  f << "\n";
  std::lock_guard lock(sim.mutex());
  std::vector<std::vector<sim::SetpointSample>> rec(axes);
  std::vector<std::size_t> first(axes, 0);
  for (int a = 0; a < axes; ++a) {
    rec[a] = sim.network().drives()[a]->record().samples();
    while (first[a] < rec[a].size() && rec[a][first[a]].time_ns < start_ns) ++first[a];
  }
  const std::size_t n = sample_count(plan.duration(), period);
  std::size_t rows = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = sample_time(i, plan.duration(), period);
    std::string line = format_number(t);
    bool ok = true;
    for (int a = 0; a < axes; ++a) {
      const std::size_t k = first[a] + i;
      if (k >= rec[a].size()) {
        ok = false;
        break;
      }
      const AxisState s = plan.state(a, t);
      line += "," + format_number(s.p) + "," +
              format_number(c.axes[a].scale.to_mm(rec[a][k].target)) + "," +
              format_number(c.axes[a].scale.to_mm(rec[a][k].actual)) + "," + format_number(s.j);
    }
    if (!ok) break;
    f << line << "\n";
    ++rows;
  }
  log.info("wrote {} ({} cycles of planned vs executed setpoints)", path, rows);
}

}  // namespace

int run(const AppOptions& o) {
  auto log = spdlog::stdout_color_mt("gantryd");
  log->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  log->set_level(spdlog::level::from_str(o.log_level));

  // --- configuration ---
  struct stat st {};
  if (::stat(o.config_path.c_str(), &st) != 0) {
    log->error("{}: cannot read the configuration", o.config_path);
    return 2;
  }
  if (auto bad = cfg::check_config_permissions(st.st_mode, o.config_path)) {
    log->error("{}", *bad);
    return 2;
  }
  std::string text;
  if (auto e = read_file(o.config_path, text)) {
    log->error("{}", *e);
    return 2;
  }
  auto loaded = cfg::parse_config(text, o.config_path);
  if (!loaded) {
    log->error("{}", loaded.error().message);
    return 2;
  }
  const cfg::Config config = loaded.value().config;
  for (const auto& w : loaded.value().warnings) log->warn("{}", w);
  const canopen::MasterConfig mc = master_config(config);
  if (auto bad = canopen::validate(mc); !bad.empty()) {
    log->error("{}: {}", o.config_path, bad);
    return 2;
  }
  if (o.check_only) {
    log->info("{}: configuration is usable ({} axes, {} us cycle, {})", o.config_path,
              config.axes.size(), config.cycle_period_us, config.interface);
    return 0;
  }

  std::optional<Job> file_job;
  if (o.job) {
    std::string jt;
    if (auto e = read_file(*o.job, jt)) {
      log->error("{}", *e);
      return 2;
    }
    auto j = parse_job_file(jt, *o.job);
    if (!j) {
      log->error("{}", j.error().message);
      return 2;
    }
    if (!j.value().has_limits) j.value().request.limits = config.machine().limits;
    if (auto v = proto::check_job(j.value().request, config.machine())) {
      log->error("{}: refused: {} ({})", *o.job, v->message, proto::to_string(v->code));
      return 1;
    }
    file_job = std::move(j).value();
  }

  // Signals are taken synchronously by the housekeeping loop: block them before any thread exists.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (auto w = lock_process_memory(); !w.empty()) log->warn("{}", w);

  // --- buses ---
  std::unique_ptr<can::InProcessNetwork> network;
  std::unique_ptr<EmbeddedSim> sim;
  std::unique_ptr<can::Bus> canopen_bus, job_bus;
  const proto::ProtocolIds ids{config.protocol_base_id};
  if (config.inprocess()) {
    network = std::make_unique<can::InProcessNetwork>([] { return monotonic_now_ns(); });
    can::InProcessBusOptions mo;
    mo.name = "gantryd-canopen";
    mo.rx_capacity = 4096;
    mo.tx_queue_capacity = 256;
    mo.filters = {can::Filter::range(0x080, 0x780), can::Filter::range(0x180, 0x780),
                  can::Filter::range(0x580, 0x780), can::Filter::range(0x700, 0x780)};
    canopen_bus = network->attach(mo);
    can::InProcessBusOptions jo;
    jo.name = "gantryd-jobs";
    jo.filters = {can::Filter::exact(ids.command())};
    job_bus = network->attach(jo);
    sim = std::make_unique<EmbeddedSim>(*network, sim_drives(config));
    log->info("in-process bus with {} simulated drives", config.axes.size());
  } else {
    can::SocketCanOptions so;
    so.filters = {can::Filter::range(0x080, 0x780), can::Filter::range(0x180, 0x780),
                  can::Filter::range(0x580, 0x780), can::Filter::range(0x700, 0x780)};
    so.tx_queue_capacity = 256;
    auto b = can::SocketCanBus::open(config.interface, so);
    if (!b) {
      log->error("{}", b.error().message);
      return 2;
    }
    canopen_bus = b.take();
    if (config.bus_jobs) {
      can::SocketCanOptions jo;
      jo.filters = {can::Filter::exact(ids.command())};
      auto j = can::SocketCanBus::open(config.interface, jo);
      if (!j) {
        log->error("{}", j.error().message);
        return 2;
      }
      job_bus = j.take();
    }
    log->info("CAN interface {} ({} bit/s)", config.interface, config.bitrate);
  }

  // --- the loop, the ring, the planner ---
  canopen::Master master(mc);
  SetpointRing ring(config.ring_slots);
  RtEventQueue events(4096);
  RtShared shared;
  CycleConfig cc;
  cc.axes = static_cast<int>(config.axes.size());
  for (int a = 0; a < cc.axes; ++a) cc.scales[a] = config.axes[a].scale;
  CycleLoop loop(cc, *canopen_bus, master, ring, events, shared);

  const double period_s = config.cycle_period_us * 1e-6;
  StreamerConfig sc;
  sc.period_s = period_s;
  sc.axes = cc.axes;
  sc.workspace_min = config.machine().workspace_min;
  sc.workspace_max = config.machine().workspace_max;
  // 250 ms of motion queued ahead: the longest a stop takes to begin, and the longest hiccup of
  // the (normal priority) planner thread the loop rides out before it runs dry and holds.
  sc.lead = std::min<std::size_t>(
      config.ring_slots - 1, std::max<std::size_t>(8, static_cast<std::size_t>(0.25 / period_s)));
  const Limits machine_limits = config.machine().limits;
  // The controlled stop ramp from wherever the stream is when a stop comes, within the machine
  // limits. A state no ramp can stop from within the limits is refused (the drives' own quick
  // stop is then the reaction).
  Streamer streamer(
      sc, ring, shared,
      [machine_limits, axes = cc.axes](const CommandedState::Snapshot& s) -> Result<Trajectory> {
        std::array<daemon::motion::AxisMotion, kMaxAxes> start{};
        for (int a = 0; a < axes; ++a) start[a] = {s.position[a], s.velocity[a], s.acceleration[a]};
        const auto stop = daemon::motion::plan_controlled_stop(
            std::span<const daemon::motion::AxisMotion>(start.data(), axes), machine_limits);
        if (!stop.within_limits) {
          return Error{ErrorCode::kInfeasible, "no stop ramp within the limits (peak ratio " +
                                                   std::to_string(stop.peak_ratio) + ")"};
        }
        return stop.to_trajectory();
      });

  // The housekeeping loop polls every millisecond, and is woken at once by the planner thread,
  // so a planned job starts without waiting for the next poll.
  std::mutex wake_mutex;
  std::condition_variable wake;
  bool woken = false;
  streamer.set_event_hook([&] {
    {
      std::lock_guard lock(wake_mutex);
      woken = true;
    }
    wake.notify_one();
  });

  ControllerConfig ctl;
  ctl.group.ids = ids;
  ctl.group.assembler.max_points = config.max_job_points;
  ctl.group.assembler.bus_jobs_enabled = config.bus_jobs;
  ctl.group.assembler.machine = config.machine();
  ctl.group.queue_length = config.job_queue;
  ctl.cycle_period_ns = std::int64_t{config.cycle_period_us} * 1000;
  ctl.status_period_ns = std::int64_t{config.status_period_ms} * 1'000'000;
  ctl.power_on_at_start = o.power_on || (file_job.has_value() && config.inprocess());
  Controller controller(ctl, config.bus_jobs || config.inprocess() ? job_bus.get() : nullptr,
                        shared, streamer, events, log);

  if (sim) {
    sim->start(monotonic_now_ns());
    sim->run_thread(100'000, config.rt_priority > 1 ? config.rt_priority - 1 : 0);
  }
  loop.start(monotonic_now_ns());
  streamer.start();
  RtThread rt;
  RtThreadOptions ro;
  ro.period_ns = std::int64_t{config.cycle_period_us} * 1000;
  ro.priority = config.rt_priority;
  ro.cpu = config.rt_cpu;
  rt.start(ro, [&](std::int64_t now) { loop.run_once(now); });
  if (!rt.realtime()) log->warn("{}", rt.warning());
  log->info("RT loop running: {} us cycle, SCHED_FIFO {}", config.cycle_period_us,
            rt.realtime() ? std::to_string(config.rt_priority) : std::string("refused"));

  // --- housekeeping ---
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  auto next_ping = std::chrono::steady_clock::now();
  std::uint64_t cycles_at_ping = 0;
  bool ready = false, job_submitted = false, shutting_down = false, record_pending = false;
  int exit_code = 0;
  auto shutdown_deadline = std::chrono::steady_clock::now();
  const auto started = std::chrono::steady_clock::now();

  for (;;) {
    const std::int64_t now = monotonic_now_ns();
    controller.run_once(now);

    if (!ready && shared.booted.load()) {
      ready = true;
      sd_notify(0, "READY=1\nSTATUS=drives booted");
      log->info("drives booted and configured; ready");
    }
    if (shared.boot_failed.load() && !ready) {
      log->error("drive boot failed; see the canopen messages above");
      exit_code = 2;
      break;
    }
    if (!ready && std::chrono::steady_clock::now() - started > std::chrono::seconds(30)) {
      log->error("drives not booted after 30 s");
      exit_code = 2;
      break;
    }
    if (watchdog && std::chrono::steady_clock::now() >= next_ping) {
      const std::uint64_t c = shared.cycles.load();
      if (c != cycles_at_ping) {  // only while the RT loop is alive
        sd_notify(0, "WATCHDOG=1");
        cycles_at_ping = c;
      }
      next_ping += std::chrono::microseconds(watchdog_usec / 2);
    }
    if (file_job && !job_submitted && shared.enabled.load() &&
        controller.state() == motion::State::kStandstill) {
      job_submitted = true;
      proto::BusJob bj;
      bj.id = kFileJobId;
      bj.start_when_planned = true;
      bj.request = file_job->request;
      log->info("job {}: from {}", kFileJobId, *o.job);
      controller.submit_job(std::move(bj));
    }
    if (o.exit_when_done && job_submitted && !shutting_down) {
      const auto st2 = controller.group().status();
      if (controller.last_done_job() == kFileJobId &&
          controller.state() == motion::State::kStandstill) {
        log->info("job {} done", kFileJobId);
        record_pending = o.record.has_value() && sim != nullptr;
        shutting_down = true;
        shutdown_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        controller.command(proto::Power{false});
      } else if (controller.state() == motion::State::kErrorStop) {
        log->error("job {} ended in ErrorStop", kFileJobId);
        exit_code = 3;
        break;
      } else if (st2.last_error != proto::ErrorCode::kOk &&
                 controller.state() == motion::State::kStandstill && st2.job == 0) {
        log->error("job {} refused ({}): see the reason above", kFileJobId,
                   proto::to_string(st2.last_error));
        exit_code = 1;
        break;
      }
    }

    timespec zero{0, 0};
    const int sig = sigtimedwait(&signals, nullptr, &zero);
    if ((sig == SIGTERM || sig == SIGINT) && !shutting_down) {
      log->info("{}: controlled stop, then drives off", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      sd_notify(0, "STOPPING=1");
      shutting_down = true;
      shutdown_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      controller.command(proto::Abort{0});
    }
    if (shutting_down) {
      const bool at_rest = !shared.moving.load() && !streamer.streaming();
      if (at_rest && shared.enabled.load() && controller.state() != motion::State::kDisabled) {
        controller.command(proto::Power{false});
      }
      if ((at_rest && !shared.enabled.load()) ||
          std::chrono::steady_clock::now() > shutdown_deadline) {
        if (std::chrono::steady_clock::now() > shutdown_deadline) {
          log->warn("shutdown: drives did not confirm disable in time");
        }
        break;
      }
    }
    std::unique_lock lock(wake_mutex);
    wake.wait_for(lock, std::chrono::milliseconds(1), [&] { return woken; });
    woken = false;
  }

  rt.stop();
  streamer.stop();
  if (sim) sim->stop_thread();
  controller.run_once(monotonic_now_ns());  // log what the loop said last
  if (record_pending) {
    // Written with every thread stopped, so copying the drives' records stalls nothing.
    if (auto plan = streamer.last_started()) {
      write_record(*o.record, *plan, period_s, shared.job_start_ns.load(), *sim, config, *log);
    }
  }
  const auto lat = rt.latency().summary();
  log->info(
      "RT loop: {} cycles, {} overruns, {} underruns, wake-up latency avg {:.1f} us max {:.1f} us",
      rt.cycles(), rt.overruns(), shared.underruns.load(), lat.avg_us, lat.max_us);
  return exit_code;
}

}  // namespace gantry::gantryd
