#pragma once
// Where pure protocol logic (the CANopen master, the simulated drives) puts the frames it wants
// sent. The caller decides what a "send" is: a fixed buffer it drains into a SocketCAN socket after
// the cycle, the bus itself, or a test's recorder. Only FrameVector allocates; the cyclic path uses
// the others and pushes frames freely.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "gantry/can/bus.hpp"
#include "gantry/can/frame.hpp"

namespace gantry::can {

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void push(const can::Frame& frame) = 0;
};

// Fixed-capacity buffer of outgoing frames. When full, further frames are counted, not stored:
// losing the tail of a burst is visible in overflow() instead of silently growing memory.
template <std::size_t Capacity>
class FrameBuffer final : public FrameSink {
 public:
  void push(const can::Frame& frame) override {
    if (size_ < Capacity) {
      frames_[size_++] = frame;
    } else {
      ++overflow_;
    }
  }
  std::span<const can::Frame> frames() const { return {frames_.data(), size_}; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const can::Frame& operator[](std::size_t i) const { return frames_[i]; }
  std::uint64_t overflow() const { return overflow_; }
  void clear() { size_ = 0; }

 private:
  std::array<can::Frame, Capacity> frames_{};
  std::size_t size_ = 0;
  std::uint64_t overflow_ = 0;
};

// Hands every frame straight to a can::Bus (SocketCAN or the in-process bus) and counts what the
// medium could not take, so the caller can report drops without inspecting each send.
class BusSink final : public FrameSink {
 public:
  explicit BusSink(can::Bus& bus) : bus_(bus) {}
  void push(const can::Frame& frame) override {
    if (bus_.send(frame) == can::SendResult::kDropped) ++dropped_;
  }
  std::uint64_t dropped() const { return dropped_; }

 private:
  can::Bus& bus_;
  std::uint64_t dropped_ = 0;
};

// Keeps every frame, growing as needed: tests, and gantry-sim's per-iteration batch.
class FrameVector final : public FrameSink {
 public:
  void push(const can::Frame& frame) override { frames.push_back(frame); }
  std::vector<can::Frame> frames;
};

}  // namespace gantry::can
