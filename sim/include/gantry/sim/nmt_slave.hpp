#pragma once
// The NMT slave of one simulated drive (CiA 301): its NMT state, the boot-up frame, the heartbeat
// it produces (0x1017) and its watch on the master's heartbeat (0x1016), the counterpart of the
// master's nmt, heartbeat_producer and heartbeat_monitor (drivers/canopen). Pure: frames and a
// time value in, frames out. What a reset or a lost master means to the device stays with the
// device (sim::Drive); this part only says that it happened.

#include <cstdint>
#include <limits>
#include <optional>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/nmt.hpp"
#include "gantry/sim/object_dictionary.hpp"

namespace gantry::sim {

using canopen::NmtCommand;
using canopen::NmtState;

class NmtSlave {
 public:
  // Reads 0x1016 sub 1 and 0x1017 from `od`, which must outlive the slave.
  NmtSlave(std::uint8_t node_id, const ObjectDictionary& od) : node_id_(node_id), od_(od) {}

  NmtState state() const { return state_; }

  // Initialisation done: the boot-up frame, then pre-operational. The producer counts its period
  // from now; the master's heartbeat is not watched until it is heard again.
  void boot(std::int64_t now_ns, can::FrameSink& out);

  // One frame on COB-ID 0: the command if it addresses this node and changes something. Start,
  // stop and enter pre-operational take effect here (start only when not already operational:
  // otherwise nullopt); the resets are the device's to carry out, ending in boot().
  std::optional<NmtCommand> on_command(const can::Frame& frame);

  // A heartbeat of `node` (any NMT state: error control works in stopped too).
  void on_heartbeat(std::uint8_t node, std::int64_t now_ns);

  // After a write of 0x1017 (the period restarts now) or of 0x1016 (the watch waits for the
  // master's next heartbeat).
  void producer_time_written(std::int64_t now_ns);
  void consumer_time_written() { consumer_armed_ = false; }

  // The heartbeat producer at t_ns, on absolute deadlines from boot; `send` false keeps the
  // schedule but sends nothing (fault injection: heartbeat stopped).
  void produce(std::int64_t t_ns, bool send, can::FrameSink& out);

  // The watch at t_ns: true once when the master's heartbeat is overdue (re-armed by the next).
  bool master_lost(std::int64_t t_ns);

  // When produce() and master_lost() next have something to do (max when nothing). `send` as for
  // produce(); `step_ns` is the caller's step, by which a timeout is seen after it expired.
  std::int64_t next_deadline_ns(bool send, std::int64_t step_ns) const;

 private:
  std::int64_t producer_period_ns() const;
  std::int64_t consumer_time_ns() const;  // 0: not watched
  void send_state(can::FrameSink& out) const;

  std::uint8_t node_id_;
  const ObjectDictionary& od_;
  NmtState state_ = NmtState::kBootUp;
  std::int64_t next_heartbeat_ns_ = 0;  // the producer's next absolute deadline
  bool consumer_armed_ = false;         // armed by the master's first heartbeat
  std::int64_t consumer_last_ns_ = 0;
};

}  // namespace gantry::sim
