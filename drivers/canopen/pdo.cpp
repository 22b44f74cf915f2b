#include "gantry/canopen/pdo.hpp"

namespace gantry::canopen {

can::Frame pack_rpdo1(std::uint8_t node, std::uint16_t controlword, std::int32_t target_position) {
  can::Frame f;
  f.id = rpdo_cob_id(0, node);
  f.len = kRpdo1Length;
  can::put_u16(&f.data[0], controlword);
  can::put_i32(&f.data[2], target_position);
  return f;
}

std::optional<CspFeedback> parse_tpdo1(const can::Frame& frame, std::uint8_t node) {
  if (frame.rtr || frame.id != tpdo_cob_id(0, node) || frame.len < kTpdo1Length) {
    return std::nullopt;
  }
  return CspFeedback{can::get_u16(&frame.data[0]), can::get_i32(&frame.data[2])};
}

}  // namespace gantry::canopen
