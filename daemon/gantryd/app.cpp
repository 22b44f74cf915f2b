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

// --- configuration ---

// The configuration, read and validated, every drive's EDS checked against the boot it will get;
// nothing (the log says why) when gantryd must not start with it.
std::optional<cfg::Config> load_config(const std::string& path, spdlog::logger& log) {
  // Checked on the opened descriptor (type, owner, mode), never through a symbolic link.
  auto text = cfg::read_trusted_file(path, "the configuration");
  if (!text) {
    log.error("{}", text.error().message);
    return std::nullopt;
  }
  auto loaded = cfg::parse_config(text.value(), path);
  if (!loaded) {
    log.error("{}", loaded.error().message);
    return std::nullopt;
  }
  for (const auto& w : loaded.value().warnings) log.warn("{}", w);
  // Every drive with an EDS is held against the boot it will get, before anything opens the bus
  // (docs/configuration.md, [drives.<node>]); vendor writes without a size take it from there.
  const std::vector<std::string> eds_refusals = cfg::check_drive_eds(
      loaded.value().config,
      [](const std::string& eds) { return cfg::read_trusted_file(eds, "the EDS"); });
  for (const auto& r : eds_refusals) log.error("{}: refusing to start: {}", path, r);
  if (!eds_refusals.empty()) return std::nullopt;
  if (Status usable = canopen::validate(master_config(loaded.value().config)); !usable) {
    log.error("{}: {}", path, usable.message());
    return std::nullopt;
  }
  return loaded.value().config;
}

// --- job loading ---

// The --job file, checked as a bus job is; or the exit code that refuses it (the log says why).
struct FileJob {
  std::optional<Job> job;
  ExitCode refused = kExitOk;
};

FileJob load_job(const std::string& path, const cfg::Config& config, spdlog::logger& log) {
  // A job file moves the machine as much as the configuration does: the same checks.
  auto text = cfg::read_trusted_file(path, "the job file");
  if (!text) {
    log.error("{}", text.error().message);
    return {std::nullopt, kExitUsage};
  }
  auto j = parse_job_file(text.value(), path);
  if (!j) {
    log.error("{}", j.error().message);
    return {std::nullopt, kExitUsage};
  }
  // The daemon plans every job time-optimally within the machine limits; a fixed timing is
  // for `gantryctl plan`. Dropping it silently would run a different motion than asked for.
  if (!j.value().durations.empty()) {
    log.error(
        "{}: refused: the job file gives durations; gantryd plans every job time-optimally "
        "(fixed durations are for `gantryctl plan`); remove `durations` to run it",
        path);
    return {std::nullopt, kExitJobRefused};
  }
  if (!j.value().has_limits) j.value().request.limits = config.machine().limits;
  if (!j.value().has_jerk_ramp) j.value().request.options.jerk_ramp = config.jerk_ramp;
  if (!j.value().has_windowing) j.value().request.options.windowing = config.windowing;
  if (!j.value().has_windowed_budget) {
    j.value().request.options.max_windowed_refine_evaluations = config.windowed_budget;
  }
  // A job file's own [[modes]] replace the configured ones (its [options] residual_tolerance
  // goes with them); without, a one-cycle job is timed against the machine's, as a bus job is.
  PlanOptions& po = j.value().request.options;
  if (po.suppress_modes.empty() && j.value().request.repetitions <= 1) {
    po.suppress_modes = config.vibration_modes();
    po.residual_tolerance = config.residual_tolerance;
  }
  if (auto v = proto::check_job(j.value().request, config.machine())) {
    log.error("{}: refused: {} ({})", path, v->message, proto::to_string(v->code));
    return {std::nullopt, kExitJobRefused};
  }
  return {std::move(j).value(), kExitOk};
}

// --- start-up ---

// Signals are taken synchronously by the housekeeping loop: blocked before any thread exists.
// SIGHUP (a closed terminal, `systemctl reload`) would otherwise end the process without a
// controlled stop; it is logged and ignored (the configuration is read at start only). A write
// to a closed pipe or socket must be an error (EPIPE) where it happens, never a killed daemon.
sigset_t block_signals() {
  std::signal(SIGPIPE, SIG_IGN);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// Real time: memory locked, SCHED_FIFO and the CPU for the RT thread. A machine's configuration
// requires them ([cycle] require_realtime): without, gantryd refuses to start, before anything
// touches the bus; the demo runs without and says so. False: refused (logged).
bool take_realtime(const cfg::Config& config, const std::string& path, spdlog::logger& log) {
  std::string not_realtime = lock_process_memory().message();
  if (config.require_realtime) {
    RtThreadOptions ro;
    ro.priority = config.rt_priority;
    ro.cpu = config.rt_cpu;
    if (const Status probe = probe_realtime(ro); !probe) {
      not_realtime += (not_realtime.empty() ? "" : "; ") + probe.message();
    }
    if (!not_realtime.empty()) {
      log.error(
          "{}: refusing to start: [cycle] require_realtime = true, but {} (set require_realtime "
          "= false to run without real-time guarantees, e.g. a demo)",
          path, not_realtime);
      return false;
    }
  } else if (!not_realtime.empty()) {
    log.warn("{}", not_realtime);
  }
  return true;
}

SystemOptions system_options(const AppOptions& o, const cfg::Config& config, bool file_job) {
  SystemOptions so;
  so.power_on = o.power_on || (file_job && config.inprocess());
  so.keep_started = o.record.has_value();
  if (!o.record) {
    // Only --record reads the simulated drives' records: without it they keep nothing. Each
    // reserves its capacity up front (2^20 setpoints, 42 MB), and mlockall makes all of it
    // resident: 126 MB of the daemon's 171 MB with three drives.
    so.adjust_sim_drives = [](std::vector<sim::DriveConfig>& drives) {
      for (sim::DriveConfig& d : drives) d.record_capacity = 0;
    };
  }
  return so;
}

// --- the lifecycle loop ---

// The housekeeping thread's life once the threads run: readiness and the watchdog to systemd,
// the --job handed in and watched, signals, the controlled shutdown. Each step returns the exit
// code when the loop is over.
class Lifecycle {
 public:
  using Clock = std::chrono::steady_clock;

  Lifecycle(const AppOptions& o, const cfg::Config& config, System& gantry,
            std::optional<Job> file_job, const sigset_t& signals, spdlog::logger& log)
      : o_(o),
        config_(config),
        gantry_(gantry),
        shared_(gantry.shared()),
        file_job_(std::move(file_job)),
        signals_(signals),
        log_(log),
        waits_for_drives_(config.boot_retry_ms > 0) {
    watchdog_ = sd_watchdog_enabled(0, &watchdog_usec_) > 0;
  }

  ExitCode run() {
    for (;;) {
      gantry_.controller().run_once(monotonic_now_ns());
      if (auto end = watch_boot()) return *end;
      ping_watchdog();
      submit_file_job();
      if (auto end = watch_file_job()) return *end;
      take_signal();
      if (shutdown_over()) return kExitOk;
      gantry_.wait(std::chrono::milliseconds(1));
    }
  }

  // --exit-when-done with --record: the job completed, its record is to be written.
  bool record_pending() const { return record_pending_; }

 private:
  // With boot retries (the default) gantryd is ready once it serves and waits for its drives
  // as long as it takes, saying which in STATUS=; without, the drives must boot within 30 s
  // (docs/operations.md, "Drives that come up late").
  std::optional<ExitCode> watch_boot() {
    const std::uint32_t missing = shared_.drives_missing.load();
    if (waits_for_drives_ && missing != notified_missing_) {
      notified_missing_ = missing;
      const std::string status = drives_status(config_, missing);
      sd_notify(0, ((ready_ ? "" : "READY=1\n") + std::string("STATUS=") + status).c_str());
      if (!ready_) log_.info("serving; {}", status);
      if (ready_ && missing == 0) log_.info("{}", status);
      ready_ = true;
    }
    if (!waits_for_drives_ && !ready_ && shared_.booted.load()) {
      ready_ = true;
      sd_notify(0, "READY=1\nSTATUS=drives booted");
      log_.info("drives booted and configured; ready");
    }
    if (shared_.boot_failed.load() && !waits_for_drives_ && !ready_) {
      log_.error("drive boot failed; see the canopen messages above");
      return kExitUsage;
    }
    if (shared_.boot_failed.load() && waits_for_drives_ && !boot_failure_said_) {
      // A drive that answered and refused its configuration: a retry would be refused the same
      // way. It stays unconfigured (POWER refused); the other drives go on.
      boot_failure_said_ = true;
      log_.error(
          "a drive refused its boot (see the canopen messages above); it stays unconfigured and "
          "POWER is refused until the cause is mended and gantryd restarted");
    }
    if (!waits_for_drives_ && !ready_ && Clock::now() - started_ > std::chrono::seconds(30)) {
      log_.error("drives not booted after 30 s");
      return kExitUsage;
    }
    return std::nullopt;
  }

  void ping_watchdog() {
    if (!watchdog_ || Clock::now() < next_ping_) return;
    const std::uint64_t c = shared_.cycles.load();
    if (c != cycles_at_ping_) {  // only while the RT loop is alive
      sd_notify(0, "WATCHDOG=1");
      cycles_at_ping_ = c;
    }
    next_ping_ += std::chrono::microseconds(watchdog_usec_ / 2);
  }

  void submit_file_job() {
    Controller& controller = gantry_.controller();
    if (!file_job_ || job_submitted_ || !shared_.enabled.load() ||
        controller.state() != motion::State::kStandstill) {
      return;
    }
    job_submitted_ = true;
    proto::BusJob bj;
    bj.id = kFileJobId;
    bj.start_when_planned = true;
    bj.request = file_job_->request;
    log_.info("job {}: from {}", kFileJobId, *o_.job);
    controller.submit_job(std::move(bj));
  }

  // --exit-when-done: how the job file's job ended.
  std::optional<ExitCode> watch_file_job() {
    if (!o_.exit_when_done || !job_submitted_ || shutting_down_) return std::nullopt;
    Controller& controller = gantry_.controller();
    const auto status = controller.group().status();
    if (controller.last_done_job() == kFileJobId &&
        controller.state() == motion::State::kStandstill) {
      log_.info("job {} done", kFileJobId);
      record_pending_ = o_.record.has_value() && gantry_.sim() != nullptr;
      begin_shutdown(std::chrono::seconds(5));
      controller.own_command(proto::Power{false});
    } else if (controller.state() == motion::State::kErrorStop) {
      log_.error("job {} ended in ErrorStop", kFileJobId);
      return kExitFault;
    } else if (status.last_error != proto::ProtocolError::kOk &&
               controller.state() == motion::State::kStandstill && status.job == 0) {
      log_.error("job {} refused ({}): see the reason above", kFileJobId,
                 proto::to_string(status.last_error));
      return kExitJobRefused;
    }
    return std::nullopt;
  }

  void take_signal() {
    timespec zero{0, 0};
    const int sig = sigtimedwait(&signals_, nullptr, &zero);
    if (sig == SIGHUP) {
      log_.warn(
          "SIGHUP: nothing reloaded (gantryd reads its configuration at start only; restart the "
          "service to apply a changed one); the motion goes on");
    }
    if ((sig == SIGTERM || sig == SIGINT) && !shutting_down_) {
      log_.info("{}: controlled stop, then drives off", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      sd_notify(0, "STOPPING=1");
      begin_shutdown(std::chrono::seconds(10));
      gantry_.controller().own_command(proto::Abort{0});
    }
  }

  void begin_shutdown(std::chrono::seconds allowed) {
    shutting_down_ = true;
    shutdown_deadline_ = Clock::now() + allowed;
  }

  // Shutting down: POWER off once at rest; over when the drives left operation enabled (or the
  // deadline passed).
  bool shutdown_over() {
    if (!shutting_down_) return false;
    Controller& controller = gantry_.controller();
    const bool at_rest = !shared_.moving.load() && !gantry_.streamer().streaming();
    if (at_rest && shared_.enabled.load() && controller.state() != motion::State::kDisabled) {
      controller.own_command(proto::Power{false});
    }
    const bool late = Clock::now() > shutdown_deadline_;
    if (!(at_rest && !shared_.enabled.load()) && !late) return false;
    if (late) log_.warn("shutdown: drives did not confirm disable in time");
    return true;
  }

  const AppOptions& o_;
  const cfg::Config& config_;
  System& gantry_;
  RtShared& shared_;
  std::optional<Job> file_job_;
  sigset_t signals_;
  spdlog::logger& log_;
  const bool waits_for_drives_;
  bool watchdog_ = false;
  std::uint64_t watchdog_usec_ = 0;
  Clock::time_point next_ping_ = Clock::now();
  std::uint64_t cycles_at_ping_ = 0;
  const Clock::time_point started_ = Clock::now();
  std::uint32_t notified_missing_ = ~0u;  // nothing said yet
  bool ready_ = false, boot_failure_said_ = false;
  bool job_submitted_ = false, shutting_down_ = false, record_pending_ = false;
  Clock::time_point shutdown_deadline_ = Clock::now();
};

// With every thread stopped: the --record file, then the RT loop's and the bus's totals.
void report_end(const AppOptions& o, const cfg::Config& config, System& gantry, bool record_pending,
                spdlog::logger& log) {
  RtShared& shared = gantry.shared();
  if (record_pending) {
    // Written with every thread stopped, so copying the drives' records stalls nothing.
    if (auto plan = gantry.streamer().last_started()) {
      write_record(*o.record, *plan, gantry.period_s(), shared.job_start_ns.load(), *gantry.sim(),
                   config, log);
    }
  }
  const auto lat = gantry.rt().latency().summary();
  log.info(
      "RT loop: {} cycles, {} overruns, {} underruns, wake-up latency avg {:.1f} us max {:.1f} us",
      gantry.rt().cycles(), gantry.rt().overruns(), shared.underruns.load(), lat.avg_us,
      lat.max_us);
  log.info("CAN (CANopen socket): {} frames queued, {} ENOBUFS, {} dropped; {} lost on receive",
           shared.tx_queued.load(), shared.tx_enobufs.load(), shared.tx_dropped.load(),
           shared.rx_overflow.load());
}

}  // namespace

ExitCode run(const AppOptions& o) {
  auto log = spdlog::stdout_color_mt("gantryd");
  log->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  log->set_level(spdlog::level::from_str(o.log_level));

  const std::optional<cfg::Config> loaded = load_config(o.config_path, *log);
  if (!loaded) return kExitUsage;
  const cfg::Config& config = *loaded;
  if (o.check_only) {
    std::size_t with_eds = 0;
    for (const auto& d : config.drives) with_eds += !d.eds.empty();
    log->info(
        "{}: configuration is usable ({} axes, {} us cycle, {}, {} drive(s) checked against "
        "their EDS)",
        o.config_path, config.axes.size(), config.cycle_period_us, config.interface, with_eds);
    return kExitOk;
  }
  FileJob file_job;
  if (o.job) {
    file_job = load_job(*o.job, config, *log);
    if (!file_job.job) return file_job.refused;
  }

  const sigset_t signals = block_signals();
  if (!take_realtime(config, o.config_path, *log)) return kExitNotRealtime;
  auto created = System::create(config, log, system_options(o, config, file_job.job.has_value()));
  if (!created) {
    log->error("{}", created.error().message);
    return kExitUsage;
  }
  System& gantry = *created.value();
  gantry.start();
  Lifecycle life(o, config, gantry, std::move(file_job.job), signals, *log);
  const ExitCode code = life.run();
  gantry.stop();
  report_end(o, config, gantry, life.record_pending(), *log);
  return code;
}

}  // namespace gantry::gantryd
