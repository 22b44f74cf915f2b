#pragma once
// Every setpoint a simulated drive took over at a SYNC, kept in memory so that a test or the
// program can compare what the master streamed with what the axis did. Capacity is reserved up
// front so that recording never allocates while frames are being handled; samples beyond it are
// counted, not stored.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gantry/result.hpp"

namespace gantry::sim {

struct SetpointSample {
  std::uint8_t node = 0;
  std::uint64_t sync_count = 0;  // SYNCs seen by the drive since start, this one included
  std::int64_t time_ns = 0;      // time of the SYNC (the clock of the caller)
  std::int32_t target = 0;       // 0x607A taking effect, counts
  std::int32_t actual = 0;       // 0x6064 at the same SYNC, counts
  bool followed = false;         // the drive was in operation enabled, CSP, so the target moved it
};

class SetpointRecord {
 public:
  explicit SetpointRecord(std::size_t capacity = 0) { samples_.reserve(capacity); }
  void reserve(std::size_t capacity) { samples_.reserve(capacity); }
  void add(const SetpointSample& s) {
    if (samples_.size() < samples_.capacity()) {
      samples_.push_back(s);
    } else {
      ++overflow_;
    }
  }
  void clear() {
    samples_.clear();
    overflow_ = 0;
  }
  const std::vector<SetpointSample>& samples() const { return samples_; }
  std::size_t capacity() const { return samples_.capacity(); }
  std::uint64_t overflow() const { return overflow_; }

 private:
  std::vector<SetpointSample> samples_;
  std::uint64_t overflow_ = 0;
};

// Writes samples as CSV (header: node,sync,time_ns,target,actual,followed); kSystem, with the
// path and errno's text, when the file cannot be written.
Status write_csv(const std::vector<SetpointSample>& samples, const std::string& path);

}  // namespace gantry::sim
