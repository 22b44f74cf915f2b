#pragma once
// gantry-sim inside the daemon's process: simulated drives on an in-process CAN network, so the
// whole system runs (demo, tests, soak) with no CAN interface at all. pump() moves frames and
// time for the drives; run_thread() does that continuously in a thread of its own, the way a
// real bus and real drives run beside the daemon.

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "gantry/can/frame_sink.hpp"
#include "gantry/can/inprocess_bus.hpp"
#include "gantry/can/pi_mutex.hpp"
#include "gantry/sim/network.hpp"

namespace gantry::runtime {

class EmbeddedSim {
 public:
  // `clock` gives the network's time (monotonic ns); configs one per simulated drive.
  EmbeddedSim(can::InProcessNetwork& network, const std::vector<sim::DriveConfig>& drives);
  ~EmbeddedSim();

  // Powers the drives on (boot-up frames).
  void start(std::int64_t now);
  // Delivers every frame waiting for the drives, then advances them to `now`.
  void pump(std::int64_t now);
  // Pumps every `step_ns` of monotonic time in a thread until stop_thread(). With a priority
  // above 0 the thread asks for SCHED_FIFO: the simulated drives stand in for hardware that the
  // host's scheduler cannot starve, and they share the in-process bus's lock with the RT loop,
  // so a starved drive thread would also stall the loop.
  void run_thread(std::int64_t step_ns, int fifo_priority = 0);
  void stop_thread();

  // Access to the drives (fault injection, records); lock while the thread runs.
  can::PiMutex& mutex() { return mutex_; }
  // Runs f(network, sink) under the lock, then sends what it emitted: fault injection that
  // produces frames (an EMCY), or a drive re-powered (boot-up).
  template <class F>
  void with_drives(F&& f) {
    std::lock_guard lock(mutex_);
    f(sim_, sink());
    bus_->flush();
  }
  sim::Network& network() { return sim_; }

 private:
  can::FrameSink& sink();
  std::unique_ptr<can::InProcessBus> bus_;
  sim::Network sim_;
  std::unique_ptr<can::BusSink> sink_;  // the drives' frames onto the bus; drops are counted
  can::PiMutex mutex_;                  // the FIFO drive thread shares it with normal threads
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace gantry::runtime
