#pragma once
// When a RESET after a fault is taken, and when it is done: the rule the housekeeping thread
// applies, pure (it is told the group's state, whether the fault's controlled stop still runs,
// and the time; it never looks at a clock or an atomic itself).
//
// Held: RESET in ErrorStop enables the drives again when power is requested. While the
// controlled stop the fault started still runs, a drive that stopped by itself (its fault
// reaction, its own quick stop) would be enabled into the rest of a stop ramp planned from where
// the axes were before the fault, and jump there. So such a RESET is held until the stop has
// ended, and every frame after it waits behind it (in the socket), so their order is kept. A stop
// that never reports its end (no ramp could be planned) holds it at most kMaxHoldNs.
//
// Done: the RT loop counts the fault clears it has served. A reset posted when the count stood
// at N is done once the count reaches N + 1; until then the latched fault is the old one, after
// that a latched fault is news.

#include <cstdint>
#include <optional>

#include "gantry/can/frame.hpp"
#include "gantry/motion/axis_group.hpp"

namespace gantry::daemon::motion {

class FaultReset {
 public:
  static constexpr std::int64_t kMaxHoldNs = 10'000'000'000;

  enum class Decision {
    kTake,  // hand the frame to the group now
    kHold,  // a RESET kept here until release(); take no frame behind it meanwhile
  };

  // A command frame (already checked to be on the command id) that came at `now`, in `state`.
  Decision on_frame(const can::Frame& frame, Origin origin, State state, bool stop_in_progress,
                    std::int64_t now);
  // A RESET is held: the frames behind it must wait.
  bool holding() const { return held_.has_value(); }

  struct Release {
    can::Frame frame;
    Origin origin = Origin::kBus;
    bool stop_still_running = false;  // taken because it waited kMaxHoldNs, not because it ended
  };
  // The held RESET, once it may be taken (the stop has ended, or it waited longer than
  // kMaxHoldNs); nothing while it must still wait or when none is held. It is held no longer.
  std::optional<Release> release(bool stop_in_progress, std::int64_t now);

  // A fault reset was posted to the RT loop while its count of served clears stood at `cleared`.
  void posted(std::uint32_t cleared) { expected_ = cleared + 1; }
  // The loop's count of served clears is `cleared`: true once, when it shows the posted reset
  // served (a RESET with no fault to clear leaves nothing pending for the next fault).
  bool served(std::uint32_t cleared);

 private:
  std::optional<can::Frame> held_;
  Origin origin_ = Origin::kBus;
  std::int64_t since_ = 0;
  std::uint32_t expected_ = 0;  // count of served clears that ends the posted reset; 0: none
};

}  // namespace gantry::daemon::motion
