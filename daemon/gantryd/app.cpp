#include "app.hpp"

#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "gantry/config/config.hpp"
#include "gantry/config/drive_eds.hpp"
#include "gantry/config/file_permissions.hpp"
#include "gantry/csv.hpp"
#include "gantry/job_file.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/runtime/system.hpp"
#include "gantry/sampling.hpp"

namespace gantry::gantryd {

namespace {

using namespace gantry::runtime;
namespace cfg = gantry::daemon::config;
namespace proto = gantry::daemon::protocol;

constexpr std::uint8_t kFileJobId = 1;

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
  log.log(rows == n ? spdlog::level::info : spdlog::level::warn,
          "wrote {} ({} cycles of planned vs executed setpoints; the plan has {})", path, rows, n);
}

// sd_notify's STATUS= line: "waiting for drives: node 3 (z), node 1 (x)" or "ready: 3 drives".
std::string drives_status(const cfg::Config& c, std::uint32_t missing) {
  if (missing == 0) return "ready: " + std::to_string(c.axes.size()) + " drives";
  std::string s = "waiting for drives:";
  const char* sep = " ";
  for (std::size_t a = 0; a < c.axes.size() && a < 32; ++a) {
    if (!(missing & (1u << a))) continue;
    s += sep + ("node " + std::to_string(c.axes[a].node_id) + " (" + c.axes[a].name + ")");
    sep = ", ";
  }
  return s;
}

}  // namespace

int run(const AppOptions& o) {
  auto log = spdlog::stdout_color_mt("gantryd");
  log->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  log->set_level(spdlog::level::from_str(o.log_level));

  // --- configuration ---
  // Checked on the opened descriptor (type, owner, mode), never through a symbolic link.
  auto text = cfg::read_trusted_file(o.config_path, "the configuration");
  if (!text) {
    log->error("{}", text.error().message);
    return 2;
  }
  auto loaded = cfg::parse_config(text.value(), o.config_path);
  if (!loaded) {
    log->error("{}", loaded.error().message);
    return 2;
  }
  for (const auto& w : loaded.value().warnings) log->warn("{}", w);
  // Every drive with an EDS is held against the boot it will get, before anything opens the bus
  // (docs/configuration.md, [drives.<node>]); vendor writes without a size take it from there.
  const std::vector<std::string> eds_refusals = cfg::check_drive_eds(
      loaded.value().config,
      [](const std::string& path) { return cfg::read_trusted_file(path, "the EDS"); });
  for (const auto& r : eds_refusals) log->error("{}: refusing to start: {}", o.config_path, r);
  if (!eds_refusals.empty()) return 2;
  const cfg::Config config = loaded.value().config;
  if (Status usable = canopen::validate(master_config(config)); !usable) {
    log->error("{}: {}", o.config_path, usable.message());
    return 2;
  }
  if (o.check_only) {
    std::size_t with_eds = 0;
    for (const auto& d : config.drives) with_eds += !d.eds.empty();
    log->info(
        "{}: configuration is usable ({} axes, {} us cycle, {}, {} drive(s) checked against "
        "their EDS)",
        o.config_path, config.axes.size(), config.cycle_period_us, config.interface, with_eds);
    return 0;
  }

  std::optional<Job> file_job;
  if (o.job) {
    // A job file moves the machine as much as the configuration does: the same checks.
    auto jt = cfg::read_trusted_file(*o.job, "the job file");
    if (!jt) {
      log->error("{}", jt.error().message);
      return 2;
    }
    auto j = parse_job_file(jt.value(), *o.job);
    if (!j) {
      log->error("{}", j.error().message);
      return 2;
    }
    // The daemon plans every job time-optimally within the machine limits; a fixed timing is
    // for `gantryctl plan`. Dropping it silently would run a different motion than asked for.
    if (!j.value().durations.empty()) {
      log->error(
          "{}: refused: the job file gives durations; gantryd plans every job time-optimally "
          "(fixed durations are for `gantryctl plan`); remove `durations` to run it",
          *o.job);
      return 1;
    }
    if (!j.value().has_limits) j.value().request.limits = config.machine().limits;
    if (!j.value().has_jerk_ramp) j.value().request.options.jerk_ramp = config.jerk_ramp;
    // A job file's own [[modes]] replace the configured ones (its [options] residual_tolerance
    // goes with them); without, a one-cycle job is timed against the machine's, as a bus job is.
    PlanOptions& po = j.value().request.options;
    if (po.suppress_modes.empty() && j.value().request.repetitions <= 1) {
      po.suppress_modes = config.vibration_modes();
      po.residual_tolerance = config.residual_tolerance;
    }
    if (auto v = proto::check_job(j.value().request, config.machine())) {
      log->error("{}: refused: {} ({})", *o.job, v->message, proto::to_string(v->code));
      return 1;
    }
    file_job = std::move(j).value();
  }

  // Signals are taken synchronously by the housekeeping loop: block them before any thread exists.
  // SIGHUP (a closed terminal, `systemctl reload`) would otherwise end the process without a
  // controlled stop; it is logged and ignored (the configuration is read at start only). A write
  // to a closed pipe or socket must be an error (EPIPE) where it happens, never a killed daemon.
  std::signal(SIGPIPE, SIG_IGN);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // Real time: memory locked, SCHED_FIFO and the CPU for the RT thread. A machine's configuration
  // requires them ([cycle] require_realtime): without, gantryd refuses to start, before anything
  // touches the bus; the demo runs without and says so.
  std::string not_realtime = lock_process_memory().message();
  if (config.require_realtime) {
    RtThreadOptions ro;
    ro.priority = config.rt_priority;
    ro.cpu = config.rt_cpu;
    if (const Status probe = probe_realtime(ro); !probe) {
      not_realtime += (not_realtime.empty() ? "" : "; ") + probe.message();
    }
    if (!not_realtime.empty()) {
      log->error(
          "{}: refusing to start: [cycle] require_realtime = true, but {} (set require_realtime "
          "= false to run without real-time guarantees, e.g. a demo)",
          o.config_path, not_realtime);
      return kExitNotRealtime;
    }
  } else if (!not_realtime.empty()) {
    log->warn("{}", not_realtime);
  }

  SystemOptions so;
  so.power_on = o.power_on || (file_job.has_value() && config.inprocess());
  so.keep_started = o.record.has_value();
  if (!o.record) {
    // Only --record reads the simulated drives' records: without it they keep nothing. Each
    // reserves its capacity up front (2^20 setpoints, 42 MB), and mlockall makes all of it
    // resident: 126 MB of the daemon's 171 MB with three drives.
    so.adjust_sim_drives = [](std::vector<sim::DriveConfig>& drives) {
      for (sim::DriveConfig& d : drives) d.record_capacity = 0;
    };
  }
  auto created = System::create(config, log, so);
  if (!created) {
    log->error("{}", created.error().message);
    return 2;
  }
  System& gantry = *created.value();
  Controller& controller = gantry.controller();
  Streamer& streamer = gantry.streamer();
  RtShared& shared = gantry.shared();
  const double period_s = gantry.period_s();
  gantry.start();

  // --- housekeeping ---
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  auto next_ping = std::chrono::steady_clock::now();
  std::uint64_t cycles_at_ping = 0;
  bool ready = false, job_submitted = false, shutting_down = false, record_pending = false;
  int exit_code = 0;
  auto shutdown_deadline = std::chrono::steady_clock::now();
  const auto started = std::chrono::steady_clock::now();
  const bool waits_for_drives = config.boot_retry_ms > 0;
  std::uint32_t notified_missing = ~0u;  // nothing said yet
  bool boot_failure_said = false;

  for (;;) {
    const std::int64_t now = monotonic_now_ns();
    controller.run_once(now);

    // With boot retries (the default) gantryd is ready once it serves and waits for its drives
    // as long as it takes, saying which in STATUS=; without, the drives must boot within 30 s
    // (docs/operations.md, "Drives that come up late").
    const std::uint32_t missing = shared.drives_missing.load();
    if (waits_for_drives && missing != notified_missing) {
      notified_missing = missing;
      const std::string status = drives_status(config, missing);
      sd_notify(0, ((ready ? "" : "READY=1\n") + std::string("STATUS=") + status).c_str());
      if (!ready) log->info("serving; {}", status);
      if (ready && missing == 0) log->info("{}", status);
      ready = true;
    }
    if (!waits_for_drives && !ready && shared.booted.load()) {
      ready = true;
      sd_notify(0, "READY=1\nSTATUS=drives booted");
      log->info("drives booted and configured; ready");
    }
    if (shared.boot_failed.load() && !waits_for_drives && !ready) {
      log->error("drive boot failed; see the canopen messages above");
      exit_code = 2;
      break;
    }
    if (shared.boot_failed.load() && waits_for_drives && !boot_failure_said) {
      // A drive that answered and refused its configuration: a retry would be refused the same
      // way. It stays unconfigured (POWER refused); the other drives go on.
      boot_failure_said = true;
      log->error(
          "a drive refused its boot (see the canopen messages above); it stays unconfigured and "
          "POWER is refused until the cause is mended and gantryd restarted");
    }
    if (!waits_for_drives && !ready &&
        std::chrono::steady_clock::now() - started > std::chrono::seconds(30)) {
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
        record_pending = o.record.has_value() && gantry.sim() != nullptr;
        shutting_down = true;
        shutdown_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        controller.own_command(proto::Power{false});
      } else if (controller.state() == motion::State::kErrorStop) {
        log->error("job {} ended in ErrorStop", kFileJobId);
        exit_code = 3;
        break;
      } else if (st2.last_error != proto::ProtocolError::kOk &&
                 controller.state() == motion::State::kStandstill && st2.job == 0) {
        log->error("job {} refused ({}): see the reason above", kFileJobId,
                   proto::to_string(st2.last_error));
        exit_code = 1;
        break;
      }
    }

    timespec zero{0, 0};
    const int sig = sigtimedwait(&signals, nullptr, &zero);
    if (sig == SIGHUP) {
      log->warn(
          "SIGHUP: nothing reloaded (gantryd reads its configuration at start only; restart the "
          "service to apply a changed one); the motion goes on");
    }
    if ((sig == SIGTERM || sig == SIGINT) && !shutting_down) {
      log->info("{}: controlled stop, then drives off", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      sd_notify(0, "STOPPING=1");
      shutting_down = true;
      shutdown_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      controller.own_command(proto::Abort{0});
    }
    if (shutting_down) {
      const bool at_rest = !shared.moving.load() && !streamer.streaming();
      if (at_rest && shared.enabled.load() && controller.state() != motion::State::kDisabled) {
        controller.own_command(proto::Power{false});
      }
      if ((at_rest && !shared.enabled.load()) ||
          std::chrono::steady_clock::now() > shutdown_deadline) {
        if (std::chrono::steady_clock::now() > shutdown_deadline) {
          log->warn("shutdown: drives did not confirm disable in time");
        }
        break;
      }
    }
    gantry.wait(std::chrono::milliseconds(1));
  }

  gantry.stop();
  if (record_pending) {
    // Written with every thread stopped, so copying the drives' records stalls nothing.
    if (auto plan = streamer.last_started()) {
      write_record(*o.record, *plan, period_s, shared.job_start_ns.load(), *gantry.sim(), config,
                   *log);
    }
  }
  const auto lat = gantry.rt().latency().summary();
  log->info(
      "RT loop: {} cycles, {} overruns, {} underruns, wake-up latency avg {:.1f} us max {:.1f} us",
      gantry.rt().cycles(), gantry.rt().overruns(), shared.underruns.load(), lat.avg_us,
      lat.max_us);
  log->info("CAN (CANopen socket): {} frames queued, {} ENOBUFS, {} dropped; {} lost on receive",
            shared.tx_queued.load(), shared.tx_enobufs.load(), shared.tx_dropped.load(),
            shared.rx_overflow.load());
  return exit_code;
}

}  // namespace gantry::gantryd
