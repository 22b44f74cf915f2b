#include "gantry/runtime/embedded_sim.hpp"

#include <pthread.h>
#include <sched.h>

#include <chrono>

#include "gantry/runtime/rt_thread.hpp"

namespace gantry::runtime {

EmbeddedSim::EmbeddedSim(can::InProcessNetwork& network,
                         const std::vector<sim::DriveConfig>& drives)
    : sim_(drives) {
  can::InProcessBusOptions opt;
  opt.name = "gantry-sim";
  opt.rx_capacity = 4096;
  opt.tx_queue_capacity = 1024;
  bus_ = network.attach(opt);
  sink_ = std::make_unique<can::BusSink>(*bus_);
}

EmbeddedSim::~EmbeddedSim() { stop_thread(); }

can::FrameSink& EmbeddedSim::sink() { return *sink_; }

void EmbeddedSim::start(std::int64_t now) {
  std::lock_guard lock(mutex_);
  sim_.start(now, *sink_);
  bus_->flush();
}

void EmbeddedSim::pump(std::int64_t now) {
  std::lock_guard lock(mutex_);
  while (auto f = bus_->receive()) sim_.handle(f->frame, now, *sink_);
  sim_.advance(now, *sink_);
  bus_->flush();
}

void EmbeddedSim::run_thread(std::int64_t step_ns, int fifo_priority) {
  stop_thread();
  stop_ = false;
  thread_ = std::thread([this, step_ns, fifo_priority] {
    pthread_setname_np(pthread_self(), "embedded_sim");
    if (fifo_priority > 0) {
      sched_param sp{};
      sp.sched_priority = fifo_priority;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // best effort: a demo runs without
    }
    while (!stop_.load()) {
      pump(monotonic_now_ns());
      std::this_thread::sleep_for(std::chrono::nanoseconds(step_ns));
    }
  });
}

void EmbeddedSim::stop_thread() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace gantry::runtime
