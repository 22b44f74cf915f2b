#pragma once
// A simulated drive on a bench: an injected clock, hand-written frames in, frames collected out.

#include <gtest/gtest.h>

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <vector>

#include "gantry/sim/drive.hpp"

namespace gantry::sim::test {

inline constexpr std::int64_t kMs = 1'000'000;

inline can::Frame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  can::Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (std::uint8_t b : bytes) f.data[i++] = b;
  return f;
}

inline std::vector<can::Frame> with_id(const std::vector<can::Frame>& frames, std::uint32_t id) {
  std::vector<can::Frame> out;
  for (const auto& f : frames) {
    if (f.id == id) out.push_back(f);
  }
  return out;
}

struct SdoResult {
  std::uint32_t abort = 0;  // 0: success
  std::int64_t value = 0;
};

inline DriveConfig bench_config(std::uint8_t node = 5) {
  DriveConfig c;
  c.node_id = node;
  c.record_capacity = 100000;
  return c;
}

class Bench {
 public:
  Bench() : Bench(bench_config()) {}
  explicit Bench(const DriveConfig& config) : drive(config) { drive.start(now, out); }
  static DriveConfig make_config(std::uint8_t node = 5) { return bench_config(node); }

  std::uint8_t id() const { return drive.node_id(); }

  // Moves the clock forward and lets the drive run its timers.
  void run_ms(double ms) { run_ns(static_cast<std::int64_t>(ms * 1e6)); }
  void run_ns(std::int64_t ns) {
    now += ns;
    drive.advance(now, out);
  }

  void receive(const can::Frame& f) { drive.handle(f, now, out); }

  std::vector<can::Frame> take() {
    std::vector<can::Frame> v = std::move(out.frames);
    out.frames.clear();
    return v;
  }

  // Sends an SDO request and returns the one reply (fails the test if there is not exactly one).
  // Other frames the request caused (EMCY, ...) stay in `out`.
  can::Frame sdo(std::initializer_list<std::uint8_t> bytes) {
    const std::size_t before = out.frames.size();
    receive(make_frame(0x600u + id(), bytes));
    std::vector<can::Frame> replies;
    std::vector<can::Frame> kept(out.frames.begin(),
                                 out.frames.begin() + static_cast<std::ptrdiff_t>(before));
    for (std::size_t i = before; i < out.frames.size(); ++i) {
      (out.frames[i].id == 0x580u + id() ? replies : kept).push_back(out.frames[i]);
    }
    out.frames = std::move(kept);
    EXPECT_EQ(replies.size(), 1u);
    return replies.empty() ? can::Frame{} : replies.front();
  }

  static std::uint32_t abort_code(const can::Frame& reply) {
    return reply.data[0] == 0x80 ? can::get_u32(&reply.data[4]) : 0;
  }

  // Expedited download with the size indicated; returns the abort code or 0.
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                      std::size_t size) {
    const std::uint8_t cmd = static_cast<std::uint8_t>(0x23 | ((4 - size) << 2));
    const can::Frame r =
        sdo({cmd, static_cast<std::uint8_t>(index), static_cast<std::uint8_t>(index >> 8), sub,
             static_cast<std::uint8_t>(value), static_cast<std::uint8_t>(value >> 8),
             static_cast<std::uint8_t>(value >> 16), static_cast<std::uint8_t>(value >> 24)});
    if (r.data[0] == 0x60) {
      EXPECT_EQ(can::get_u16(&r.data[1]), index);
      EXPECT_EQ(r.data[3], sub);
      return 0;
    }
    EXPECT_EQ(r.data[0], 0x80);
    return abort_code(r);
  }

  // Expedited upload; value is the raw little-endian number (unsigned).
  SdoResult read(std::uint16_t index, std::uint8_t sub) {
    const can::Frame r = sdo({0x40, static_cast<std::uint8_t>(index),
                              static_cast<std::uint8_t>(index >> 8), sub, 0, 0, 0, 0});
    if (r.data[0] == 0x80) return {abort_code(r), 0};
    EXPECT_EQ(r.data[0] & 0xF3, 0x43) << "not an expedited upload reply";
    const std::size_t n = 4 - ((r.data[0] >> 2) & 3);
    std::uint32_t raw = can::get_u32(&r.data[4]);
    if (n < 4) raw &= (1u << (8 * n)) - 1;
    return {0, raw};
  }

  void nmt(std::uint8_t command, std::uint8_t node = 0) {
    receive(make_frame(0x000, {command, node}));
  }
  void sync() { receive(make_frame(0x080, {})); }

  // RPDO1 with the default mapping: controlword + target.
  void rpdo1(std::uint16_t cw, std::int32_t target) {
    can::Frame f;
    f.id = 0x200u + id();
    f.len = 6;
    can::put_u16(&f.data[0], cw);
    can::put_i32(&f.data[2], target);
    receive(f);
  }

  // Mode CSP and the enable sequence by SDO (the drive reacts to SDO writes at once).
  void enable_csp_by_sdo() {
    ASSERT_EQ(write(0x6060, 0, 8, 1), 0u);
    ASSERT_EQ(write(0x607A, 0, static_cast<std::uint32_t>(drive.actual_position()), 4), 0u);
    ASSERT_EQ(write(0x6040, 0, 0x06, 2), 0u);
    ASSERT_EQ(write(0x6040, 0, 0x07, 2), 0u);
    ASSERT_EQ(write(0x6040, 0, 0x0F, 2), 0u);
    ASSERT_EQ(drive.state(), Cia402State::kOperationEnabled);
  }

  std::int64_t now = 0;
  Drive drive;
  can::FrameVector out;
};

}  // namespace gantry::sim::test
