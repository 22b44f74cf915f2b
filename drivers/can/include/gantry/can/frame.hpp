#pragma once
// A classic CAN frame as the whole project passes it around: plain data, no socket types, so that
// protocol logic (drivers/canopen, sim/, the job protocol) stays free of I/O.

#include <array>
#include <cstdint>
#include <cstring>

namespace gantry::can {

// The 11 bits of a standard (CAN 2.0A) identifier: the highest identifier, and the mask that
// compares all of it.
inline constexpr std::uint32_t kStandardIdMask = 0x7FF;

struct Frame {
  std::uint32_t id = 0;  // 11-bit identifier (extended ids are not used by the project)
  std::uint8_t len = 0;  // data length code, 0..8
  bool rtr = false;      // remote transmission request
  std::array<std::uint8_t, 8> data{};

  bool operator==(const Frame& o) const {
    return id == o.id && len == o.len && rtr == o.rtr &&
           std::memcmp(data.data(), o.data.data(), len) == 0;
  }
};

// A frame as received, with the time it arrived (monotonic clock, nanoseconds; the in-process bus
// stamps the time given by its caller).
struct ReceivedFrame {
  Frame frame;
  std::int64_t timestamp_ns = 0;
};

// Little-endian field access, the byte order of CANopen and of the job protocol.
inline void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline std::int32_t get_i32(const std::uint8_t* p) { return static_cast<std::int32_t>(get_u32(p)); }
inline void put_i32(std::uint8_t* p, std::int32_t v) { put_u32(p, static_cast<std::uint32_t>(v)); }

}  // namespace gantry::can
