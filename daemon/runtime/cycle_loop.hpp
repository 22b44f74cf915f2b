#pragma once
// The body of the RT loop, one call per cycle: read what arrived, pop one setpoint, hand the
// targets to the CANopen master (RPDOs, then SYNC), publish state. Takes the time as an argument
// and does no waiting of its own, so tests drive it with an injected clock; rt_thread.hpp wraps
// it in a SCHED_FIFO thread with absolute deadlines. No allocation, no locks, no logging (a
// test counts allocations around it).

#include <array>
#include <cstdint>

#include "can/bus.hpp"
#include "canopen/axis_scale.hpp"
#include "canopen/master.hpp"
#include "runtime/rt_event.hpp"
#include "runtime/rt_shared.hpp"
#include "runtime/setpoint_ring.hpp"

namespace gantry::runtime {

struct CycleConfig {
  int axes = 3;
  std::array<canopen::AxisScale, kMaxAxes> scales{};
  // The CAN controller error passive for longer than this is a fault (FAULT bus_off); 0 = never.
  std::int64_t error_passive_limit_ns = 0;
};

class CycleLoop {
 public:
  CycleLoop(const CycleConfig& config, can::Bus& bus, canopen::Master& master, SetpointRing& ring,
            RtEventQueue& events, RtShared& shared);

  // Starts the master (boot of every drive). Call once, before the first run_once().
  void start(std::int64_t now);
  // One cycle at time `now`.
  void run_once(std::int64_t now);

 private:
  void receive(std::int64_t now);
  void serve_requests(std::int64_t now);
  void take_setpoint(std::int64_t now);
  void forward_master_events();
  void publish();
  void watch_error_passive(std::int64_t now);
  // Latches the first fault for the housekeeping thread; later ones only go to the event queue.
  void latch_fault(FaultSource source, std::uint32_t kind, std::uint8_t node, std::uint32_t code,
                   std::uint32_t detail);
  // The EMCY error code a drive sent last while in error (0 if none), for the FAULT detail.
  std::uint32_t emcy_code_of(std::uint8_t node) const;

  // Frames the master produces go straight to the bus; drops are counted.
  class Sink final : public canopen::FrameSink {
   public:
    explicit Sink(can::Bus& bus) : bus_(bus) {}
    void push(const can::Frame& f) override {
      if (bus_.send(f) == can::SendResult::kDropped) ++dropped;
    }
    std::uint64_t dropped = 0;

   private:
    can::Bus& bus_;
  };

  CycleConfig config_;
  can::Bus& bus_;
  canopen::Master& master_;
  SetpointRing& ring_;
  RtEventQueue& events_;
  RtShared& shared_;
  Sink sink_;

  std::array<std::int32_t, kMaxAxes> targets_{};  // counts commanded this cycle
  Setpoint last_{};                               // the setpoint being held
  bool have_setpoint_ = false;
  bool moving_ = false;
  bool was_enabled_ = false;
  std::uint64_t underrun_run_ = 0;
  std::int64_t passive_since_ = -1;  // the controller is error passive since then; -1 = it is not
  bool passive_reported_ = false;
  std::uint32_t served_[5] = {};
  std::int64_t now_ = 0;
};

}  // namespace gantry::runtime
