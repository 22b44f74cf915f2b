#include "gantry/motion/fault_reset.hpp"

#include <variant>

#include "gantry/protocol/command.hpp"

namespace gantry::daemon::motion {

FaultReset::Decision FaultReset::on_frame(const can::Frame& frame, Origin origin, State state,
                                          bool stop_in_progress, std::int64_t now) {
  if (state != State::kErrorStop || !stop_in_progress) return Decision::kTake;
  const auto decoded = protocol::decode_command(frame);
  const auto* command = std::get_if<protocol::Command>(&decoded);
  if (command == nullptr || !std::holds_alternative<protocol::Reset>(*command)) {
    return Decision::kTake;
  }
  held_ = frame;
  origin_ = origin;
  since_ = now;
  return Decision::kHold;
}

std::optional<FaultReset::Release> FaultReset::release(bool stop_in_progress, std::int64_t now) {
  if (!held_ || (stop_in_progress && now - since_ <= kMaxHoldNs)) return std::nullopt;
  Release r{*held_, origin_, stop_in_progress};
  held_.reset();
  return r;
}

bool FaultReset::served(std::uint32_t cleared) {
  if (expected_ == 0 || cleared < expected_) return false;
  expected_ = 0;
  return true;
}

}  // namespace gantry::daemon::motion
