#pragma once
// A bounded FIFO whose storage is allocated once, at construction. Push and pop never allocate,
// which is what the CAN media need on the cyclic path. Not thread-safe: each owner guards it as it
// sees fit.

#include <cstddef>
#include <optional>
#include <vector>

namespace gantry::can {

template <class T>
class FixedQueue {
 public:
  explicit FixedQueue(std::size_t capacity = 0) : slots_(capacity) {}

  std::size_t capacity() const { return slots_.size(); }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == slots_.size(); }

  // False when full (the value is not stored).
  bool push(const T& value) {
    if (full()) return false;
    slots_[(head_ + size_) % slots_.size()] = value;
    ++size_;
    return true;
  }
  const T& front() const { return slots_[head_]; }
  void pop_front() {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  std::optional<T> pop() {
    if (empty()) return std::nullopt;
    T value = slots_[head_];
    pop_front();
    return value;
  }
  void clear() { head_ = size_ = 0; }

 private:
  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace gantry::can
