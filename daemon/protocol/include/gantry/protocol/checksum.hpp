#pragma once
// The job checksum: the sum of every data byte of every frame of a job from its BEGIN up to the
// frame before COMMIT, modulo 65536. CAN's own CRC already protects each frame; this sum is
// there for completeness end to end (a lost, foreign or mistyped frame), and a person can
// compute it by hand or with one line of shell (docs/job-protocol.md). Rejected frames are not
// part of the job and do not count.

#include <cstdint>
#include <span>

#include "gantry/can/frame.hpp"

namespace gantry::daemon::protocol {

class JobChecksum {
 public:
  void add(const can::Frame& f) {
    for (int i = 0; i < f.len; ++i) sum_ = static_cast<std::uint16_t>(sum_ + f.data[i]);
  }
  std::uint16_t value() const { return sum_; }
  void clear() { sum_ = 0; }

 private:
  std::uint16_t sum_ = 0;
};

inline std::uint16_t job_checksum(std::span<const can::Frame> frames) {
  JobChecksum c;
  for (const auto& f : frames) c.add(f);
  return c.value();
}

}  // namespace gantry::daemon::protocol
