#pragma once
// The lock-free single-producer / single-consumer ring between the planner thread and the RT
// loop: boost::lockfree::spsc_queue, wait-free on both sides, storage allocated once at
// construction. Only the planner pushes and only the RT loop pops.

#include <boost/lockfree/spsc_queue.hpp>
#include <cstddef>

#include "gantry/runtime/setpoint.hpp"

namespace gantry::runtime {

class SetpointRing {
 public:
  explicit SetpointRing(std::size_t capacity) : queue_(capacity), capacity_(capacity) {}
  bool push(const Setpoint& s) { return queue_.push(s); }         // planner thread only
  bool pop(Setpoint& s) { return queue_.pop(s); }                 // RT thread only
  std::size_t queued() const { return queue_.read_available(); }  // either side, approximate
  std::size_t capacity() const { return capacity_; }
  void drain() {  // RT thread only
    Setpoint s;
    while (queue_.pop(s)) {
    }
  }

 private:
  boost::lockfree::spsc_queue<Setpoint> queue_;
  std::size_t capacity_;
};

}  // namespace gantry::runtime
