#pragma once
// The simulated drives sharing one bus: each received frame goes to every drive, as on CAN. Pure
// logic like Drive; the program (or a test) owns the bus and the clock.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "gantry/result.hpp"
#include "gantry/sim/drive.hpp"

namespace gantry::sim {

class Network {
 public:
  explicit Network(const std::vector<DriveConfig>& configs);

  void start(std::int64_t now_ns, can::FrameSink& out);
  void handle(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);
  void advance(std::int64_t now_ns, can::FrameSink& out);

  // Earliest next_deadline_ns() of the drives.
  std::int64_t next_deadline_ns() const;

  Drive* find(std::uint8_t node_id);
  std::vector<std::unique_ptr<Drive>>& drives() { return drives_; }
  const std::vector<std::unique_ptr<Drive>>& drives() const { return drives_; }

  // The setpoint records of all drives in one list, ordered by time, then node.
  std::vector<SetpointSample> merged_record() const;

 private:
  // Switches the drives' supplies as their DriveConfig power_* times say.
  void apply_power(std::int64_t now_ns, can::FrameSink& out);
  // The next power switch still to come, per drive (max when none).
  std::int64_t next_power_switch(std::size_t i) const;

  struct PowerPlan {
    bool on = false, off = false, back = false;  // still to come
  };
  std::vector<std::unique_ptr<Drive>> drives_;
  std::vector<PowerPlan> power_;
  std::int64_t start_ns_ = 0;
};

// Parses "1,2,3" into node ids (1..127, no duplicates); kBadInput naming the bad item.
Result<std::vector<std::uint8_t>> parse_node_list(std::string_view text);

// One line of the control channel (see docs/canopen.md, "gantry-sim"), applied to the network.
// Returns the reply: "ok ..." or "error: ...".
std::string run_control_command(Network& network, std::string_view line, std::int64_t now_ns,
                                can::FrameSink& out);

}  // namespace gantry::sim
