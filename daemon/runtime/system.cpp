#include "gantry/runtime/system.hpp"

#include <spdlog/spdlog.h>

#include <array>
#include <cmath>

#include "gantry/canopen/cob_id.hpp"
#include "gantry/config/drive_setup.hpp"
#include "gantry/controlled_stop.hpp"
#include "gantry/socketcan/socketcan_bus.hpp"

namespace gantry::runtime {

namespace cfg = daemon::config;
namespace proto = daemon::protocol;

canopen::MasterConfig master_config(const cfg::Config& c) {
  canopen::MasterConfig mc;
  mc.node_id = c.master_node_id;
  mc.cycle_period_us = c.cycle_period_us;
  mc.heartbeat_period_ms = c.master_heartbeat_ms;
  // Three missed heartbeats of a drive count as loss.
  mc.drive_heartbeat_timeout_ns = std::int64_t{c.drive_producer_heartbeat_ms} * 3'000'000;
  mc.max_missed_tpdo = c.tpdo_silence_cycles;
  mc.boot_retry_initial_ns = std::int64_t{c.boot_retry_ms} * 1'000'000;
  mc.boot_retry_max_ns = std::int64_t{c.boot_retry_max_ms} * 1'000'000;
  for (const cfg::BusDrive& d : c.bus_drives()) mc.drives.push_back(cfg::drive_setup(c, d));
  return mc;
}

namespace {

// Records between the RT loop and the job trace: 2 s of 1 ms cycles, for housekeeping passes
// that come late on a loaded machine.
constexpr std::size_t kJobTraceQueue = 2048;

std::vector<sim::DriveConfig> sim_drives(const cfg::Config& c) {
  std::vector<sim::DriveConfig> v;
  for (const cfg::BusDrive& b : c.bus_drives()) {
    sim::DriveConfig d;
    d.node_id = b.node_id;
    d.axis.counts_per_mm = b.scale.counts_per_mm;
    if (b.second) {
      // The second drive of a dual-drive axis starts square with the first (which stands at 0
      // counts): at the counts its own scale gives the first drive's axis position.
      const cfg::AxisConfig& a = c.axes[b.axis];
      const auto counts = b.scale.to_counts(a.scale.to_mm(0)).value_or(0);
      d.axis.initial_position_mm = counts / b.scale.counts_per_mm;
    }
    v.push_back(d);
  }
  return v;
}

// The frames the CANopen master listens to: EMCY, TPDO1, SDO responses, heartbeats.
std::vector<can::Filter> canopen_filters() {
  constexpr std::uint32_t kBlock = canopen::kFunctionCodeMask;  // every node of a function code
  return {can::Filter::range(canopen::kCobEmcy, kBlock),
          can::Filter::range(canopen::kCobTpdo[0], kBlock),
          can::Filter::range(canopen::kCobSdoResponse, kBlock),
          can::Filter::range(canopen::kCobHeartbeat, kBlock)};
}

}  // namespace

System::System(const cfg::Config& config, std::shared_ptr<spdlog::logger> log,
               const SystemOptions& options)
    : config_(config), log_(std::move(log)), options_(options), ring_(config.ring_slots) {}

System::~System() { stop(); }

Result<std::unique_ptr<System>> System::create(const cfg::Config& config,
                                               std::shared_ptr<spdlog::logger> log,
                                               const SystemOptions& options) {
  const canopen::MasterConfig mc = master_config(config);
  if (Status usable = canopen::validate(mc); !usable) {
    return Error{usable.code(), config.source + ": " + usable.message()};
  }
  std::unique_ptr<System> s(new System(config, log, options));
  const proto::ProtocolIds ids{config.protocol_base_id};
  if (!config.control_socket.empty()) {
    // First, before any bus or thread: a path that cannot be ours stops the start at once, and
    // the socket's mode comes from a moment's umask, which no other thread may see.
    ControlSocketOptions co;
    co.path = config.control_socket;
    co.group = config.control_group;
    co.command_id = ids.command();
    co.reply_id = ids.reply();
    auto cs = ControlSocket::open(co, log);
    if (!cs) return cs.error();
    s->control_ = std::move(cs).value();
  }
  // Job-protocol frames have a socket of their own, so the RT loop's socket sees CANopen only.
  // It is opened even with bus_jobs off: STATUS, STOP and ABORT still come that way.
  if (config.inprocess()) {
    s->network_ = std::make_unique<can::InProcessNetwork>([] { return monotonic_now_ns(); });
    can::InProcessBusOptions mo;
    mo.name = "gantryd-canopen";
    mo.rx_capacity = 4096;
    mo.tx_queue_capacity = 256;
    mo.filters = canopen_filters();
    s->canopen_bus_ = s->network_->attach(mo);
    can::InProcessBusOptions jo;
    jo.name = "gantryd-jobs";
    jo.filters = {can::Filter::exact(ids.command())};
    s->job_bus_ = s->network_->attach(jo);
    std::vector<sim::DriveConfig> drives = sim_drives(config);
    if (options.adjust_sim_drives) options.adjust_sim_drives(drives);
    s->sim_ = std::make_unique<EmbeddedSim>(*s->network_, drives);
    log->info("in-process bus with {} simulated drives", drives.size());
  } else {
    can::SocketCanOptions so;
    so.filters = canopen_filters();
    so.tx_queue_capacity = 256;
    auto b = can::SocketCanBus::open(config.interface, so);
    if (!b) return b.error();
    s->canopen_bus_ = std::move(b).value();
    can::SocketCanOptions jo;
    jo.filters = {can::Filter::exact(ids.command())};
    auto j = can::SocketCanBus::open(config.interface, jo);
    if (!j) return j.error();
    s->job_bus_ = std::move(j).value();
    log->info("CAN interface {} ({} bit/s)", config.interface, config.bitrate);
  }

  s->master_ = std::make_unique<canopen::Master>(mc);
  CycleConfig cc;
  cc.axes = static_cast<int>(config.axes.size());
  {
    const std::vector<cfg::BusDrive> drives = config.bus_drives();
    for (std::size_t d = 0; d < drives.size() && d < cc.scales.size(); ++d) {
      cc.scales[d] = drives[d].scale;
      cc.drive_axis[d] = drives[d].axis;
      if (drives[d].second && drives[d].axis < kMaxAxes) {
        cc.second_drive[drives[d].axis] = static_cast<int>(d);
        cc.skew_window_mm[drives[d].axis] = config.axes[drives[d].axis].skew_window_mm;
      }
    }
  }
  cc.error_passive_limit_ns = std::int64_t{config.error_passive_ms} * 1'000'000;
  cc.period_s = config.cycle_period_us * 1e-6;
  cc.limits = config.machine().limits;
  cc.underrun_fault_cycles = config.underrun_fault_cycles;
  cc.overrun_fault_cycles = config.overrun_fault_cycles;
  cc.max_late_ns = std::int64_t{config.max_late_us} * 1000;
  cc.position_tolerance_mm = config.following_error_mm;
  // A jog keeps the soft limits and, symmetric, the narrower side of each machine limit.
  for (int a = 0; a < cc.axes && a < kMaxAxes; ++a) {
    const cfg::AxisConfig& ax = config.axes[a];
    cc.jog_limits[a] = {ax.min_mm,
                        ax.max_mm,
                        std::min(-ax.limits.v_min, ax.limits.v_max),
                        std::min(-ax.limits.a_min, ax.limits.a_max),
                        std::min(-ax.limits.j_min, ax.limits.j_max),
                        config.jerk_ramp};
  }
  cc.jog_deadman_ns = std::int64_t{config.jog_deadman_ms} * 1'000'000;
  s->loop_ = std::make_unique<CycleLoop>(cc, *s->canopen_bus_, *s->master_, s->ring_, s->events_,
                                         s->shared_);

  const double period_s = config.cycle_period_us * 1e-6;
  StreamerConfig sc;
  sc.period_s = period_s;
  sc.axes = cc.axes;
  sc.workspace_min = config.machine().workspace_min;
  sc.workspace_max = config.machine().workspace_max;
  sc.warm_up_limits = config.machine().limits;
  sc.machine_limits = config.machine().limits;
  sc.stream_windows = true;
  sc.keep_started = options.keep_started;
  // [cycle] lead_ms of motion queued ahead (250 ms): the longest a stop takes to begin, and the
  // longest hiccup of the (normal priority) planner thread the loop rides out before it runs dry
  // (which ends the job: FAULT setpoint_underrun).
  sc.lead = std::min<std::size_t>(
      config.ring_slots - 1,
      std::max<std::size_t>(8, static_cast<std::size_t>(config.lead_ms * 1e-3 / period_s)));
  // The controlled stop ramp from wherever the stream is when a stop comes, within the machine
  // limits. A state no ramp can stop from within the limits is refused: the controller then asks
  // the drives for their own quick stop and the group goes to ErrorStop (FAULT stop_failed).
  const Limits machine_limits = config.machine().limits;
  const int axes = cc.axes;
  StopPlanner stop_planner = options.stop_planner;
  if (!stop_planner) {
    stop_planner = [machine_limits,
                    axes](const CommandedState::Snapshot& st) -> Result<Trajectory> {
      std::array<AxisMotion, kMaxAxes> start{};
      for (int a = 0; a < axes; ++a)
        start[a] = {st.position[a], st.velocity[a], st.acceleration[a]};
      const auto stop =
          plan_controlled_stop(std::span<const AxisMotion>(start.data(), axes), machine_limits);
      if (!stop.within_limits) {
        return Error{ErrorCode::kInfeasible, "no stop ramp within the limits (peak ratio " +
                                                 std::to_string(stop.peak_ratio) + ")"};
      }
      return stop.to_trajectory();
    };
  }
  s->streamer_ = std::make_unique<Streamer>(sc, s->ring_, s->shared_, std::move(stop_planner));
  // The housekeeping loop polls every millisecond and is woken at once by the planner thread, so
  // a planned job starts without waiting for the next poll.
  System* self = s.get();
  s->streamer_->set_event_hook([self] {
    {
      std::lock_guard lock(self->wake_mutex_);
      self->woken_ = true;
    }
    self->wake_.notify_one();
  });

  ControllerConfig ctl;
  ctl.group = cfg::axis_group_settings(config);
  ctl.cycle_period_ns = std::int64_t{config.cycle_period_us} * 1000;
  ctl.status_period_ns = std::int64_t{config.status_period_ms} * 1'000'000;
  ctl.power_on_at_start = options.power_on;
  for (const auto& a : config.axes) {
    ctl.axis_nodes.push_back(a.node_id);
    ctl.axis_names.push_back(a.name);
    ctl.second_nodes.push_back(a.second_node);
  }
  s->controller_ = std::make_unique<Controller>(ctl, s->job_bus_.get(), s->shared_, *s->streamer_,
                                                s->events_, log);
  if (s->control_) s->controller_->set_local(s->control_.get());
  if (config.trace_cycles > 0) {
    // Allocated here, once: the rows, and a queue that holds what the loop pushes between two
    // housekeeping passes many times over (the loop drops a record when it is full, never waits).
    TraceStoreOptions to;
    to.capacity = config.trace_cycles;
    to.settle_cycles = config.trace_settle_cycles;
    to.axes = cc.axes;
    s->job_trace_ = std::make_unique<TraceStore>(to);
    s->job_trace_queue_ = std::make_unique<SetpointTrace>(kJobTraceQueue);
    s->loop_->set_job_trace(s->job_trace_queue_.get());
    s->controller_->set_trace(s->job_trace_queue_.get(), s->job_trace_.get());
    if (s->control_) {
      std::vector<proto::TraceAxis> names;
      for (const auto& a : config.axes)
        names.push_back({a.name, a.scale.counts_per_mm, a.scale.sign, a.scale.offset_counts});
      s->control_->set_trace(s->job_trace_.get(), std::move(names), config.cycle_period_us);
    }
  }
  return s;
}

void System::start() {
  if (started_) return;
  started_ = true;
  if (sim_) {
    sim_->start(monotonic_now_ns());
    sim_->run_thread(100'000,
                     options_.realtime && config_.rt_priority > 1 ? config_.rt_priority - 1 : 0);
  }
  loop_->start(monotonic_now_ns());
  streamer_->start();
  RtThreadOptions ro;
  ro.period_ns = std::int64_t{config_.cycle_period_us} * 1000;
  ro.priority = options_.realtime ? config_.rt_priority : 0;
  ro.cpu = config_.rt_cpu;
  rt_.start(ro, [this](std::int64_t now) { loop_->run_once(now, rt_.timing()); });
  if (options_.realtime && !rt_.warning().empty()) log_->warn("{}", rt_.warning());
  log_->info("RT loop running: {} us cycle, {}", config_.cycle_period_us,
             rt_.realtime() ? "SCHED_FIFO " + std::to_string(config_.rt_priority)
                            : std::string("normal scheduling"));
}

void System::trace_setpoints(std::size_t capacity) {
  if (started_) return;
  trace_ = std::make_unique<SetpointTrace>(capacity);
  loop_->set_trace(trace_.get());
}

void System::wait(std::chrono::milliseconds timeout) {
  std::unique_lock lock(wake_mutex_);
  wake_.wait_for(lock, timeout, [&] { return woken_; });
  woken_ = false;
}

void System::stop() {
  if (!started_) return;
  started_ = false;
  rt_.stop();
  if (streamer_) streamer_->stop();
  if (sim_) sim_->stop_thread();
  controller_->run_once(monotonic_now_ns());  // log what the loop said last
}

}  // namespace gantry::runtime
