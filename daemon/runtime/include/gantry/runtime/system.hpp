#pragma once
// The whole running gantry, built from a configuration: the CAN buses (SocketCAN, or the
// in-process bus with simulated drives), the CANopen master, the ring, the RT loop and its
// thread, the planner thread and the housekeeping controller. gantryd's main runs one; the
// end-to-end and fault tests run one in-process and reach into it (fault injection on the
// simulated drives, the state machine, the counters).

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>

#include "gantry/can/bus.hpp"
#include "gantry/can/inprocess_bus.hpp"
#include "gantry/canopen/master.hpp"
#include "gantry/config/config.hpp"
#include "gantry/result.hpp"
#include "gantry/runtime/controller.hpp"
#include "gantry/runtime/cycle_loop.hpp"
#include "gantry/runtime/embedded_sim.hpp"
#include "gantry/runtime/rt_thread.hpp"
#include "gantry/runtime/streamer.hpp"

namespace gantry::runtime {

struct SystemOptions {
  bool power_on = false;  // enable the drives once they are booted
  bool realtime = true;   // SCHED_FIFO as configured (false: normal scheduling, for tests)
  // Plans the controlled stop ramps; empty = plan_controlled_stop within the machine limits.
  // Tests give one that fails, to see what happens when no ramp can be planned.
  StopPlanner stop_planner;
  // Keep the trajectory of the job started last, laid out, for records (Streamer::last_started:
  // tests, `gantryd --record`). Costs memory in proportion to the job; gantryd keeps it only
  // with --record, and streams long jobs window by window otherwise.
  bool keep_started = true;
  // In-process only: changes the simulated drives before they are made (tests: a drive powered
  // late or never, sim::DriveConfig::power_*).
  std::function<void(std::vector<sim::DriveConfig>&)> adjust_sim_drives;
};

class System {
 public:
  static Result<std::unique_ptr<System>> create(const daemon::config::Config& config,
                                                std::shared_ptr<spdlog::logger> log,
                                                const SystemOptions& options);
  ~System();

  // Starts the simulated drives (in-process), the RT loop and the planner thread.
  void start();
  // Before start(): the RT loop pushes what it commanded in every cycle into a queue of this
  // size, which trace() gives (drain it often: a full queue drops).
  void trace_setpoints(std::size_t capacity);
  SetpointTrace* trace() { return trace_.get(); }
  // One housekeeping pass (the caller's thread is the housekeeping thread).
  void housekeeping(std::int64_t now) { controller_->run_once(now); }
  // Sleeps up to `timeout`, or less when the planner thread has news.
  void wait(std::chrono::milliseconds timeout);
  // Stops every thread; the objects stay readable (records, counters).
  void stop();

  Controller& controller() { return *controller_; }
  Streamer& streamer() { return *streamer_; }
  RtShared& shared() { return shared_; }
  const RtThread& rt() const { return rt_; }
  EmbeddedSim* sim() { return sim_.get(); }
  // The in-process CAN network (interface "inprocess"), else null: tests inject bus events and
  // listen to the job protocol's replies on it.
  can::InProcessNetwork* network() { return network_.get(); }
  ControlSocket* control_socket() { return control_.get(); }
  // The job trace ([trace] cycles; null when 0), filled by the housekeeping passes.
  const TraceStore* job_trace() const { return job_trace_.get(); }
  // For diagnostics only: the master belongs to the RT thread while it runs.
  const canopen::Master& master() const { return *master_; }
  const daemon::config::Config& config() const { return config_; }
  double period_s() const { return config_.cycle_period_us * 1e-6; }

 private:
  System(const daemon::config::Config& config, std::shared_ptr<spdlog::logger> log,
         const SystemOptions& options);

  daemon::config::Config config_;
  std::shared_ptr<spdlog::logger> log_;
  SystemOptions options_;
  std::unique_ptr<can::InProcessNetwork> network_;
  std::unique_ptr<EmbeddedSim> sim_;
  std::unique_ptr<can::Bus> canopen_bus_, job_bus_;
  std::unique_ptr<canopen::Master> master_;
  std::unique_ptr<ControlSocket> control_;  // [access] control_socket, if configured
  SetpointRing ring_;
  RtEventQueue events_{4096};
  RtShared shared_;
  std::unique_ptr<CycleLoop> loop_;
  std::unique_ptr<SetpointTrace> trace_;
  // The RT loop's records for the job trace, and the trace (runtime/trace_store.hpp).
  std::unique_ptr<SetpointTrace> job_trace_queue_;
  std::unique_ptr<TraceStore> job_trace_;
  std::unique_ptr<Streamer> streamer_;
  std::unique_ptr<Controller> controller_;
  RtThread rt_;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool woken_ = false;
  bool started_ = false;
};

// The CANopen master's configuration for this gantry's configuration.
canopen::MasterConfig master_config(const daemon::config::Config& c);

}  // namespace gantry::runtime
