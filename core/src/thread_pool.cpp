#include "gantry/thread_pool.hpp"

#include <algorithm>

namespace gantry {

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

// Indices are handed out one at a time under the lock: the tasks this pool is for (a window of a
// plan, tens of microseconds) are long against a lock, and it keeps the pool simple.
int ThreadPool::run_batch() {
  int ran = 0;
  std::unique_lock lock(mutex_);
  while (task_ != nullptr && next_ < count_) {
    const int i = next_++;
    const std::function<void(int)>* task = task_;
    lock.unlock();
    (*task)(i);
    ++ran;
    lock.lock();
    if (++finished_ == count_) done_.notify_all();
  }
  return ran;
}

void ThreadPool::work() {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return quit_ || batch_ != seen; });
      if (quit_) return;
      seen = batch_;
    }
    run_batch();
  }
}

void ThreadPool::parallel_for(int count, const std::function<void(int)>& task) {
  if (count <= 0) return;
  if (workers_.empty() || count == 1) {
    for (int i = 0; i < count; ++i) task(i);
    return;
  }
  std::lock_guard call(call_);
  {
    std::lock_guard lock(mutex_);
    task_ = &task;
    count_ = count;
    next_ = 0;
    finished_ = 0;
    ++batch_;
  }
  wake_.notify_all();
  run_batch();
  std::unique_lock lock(mutex_);
  done_.wait(lock, [&] { return finished_ == count_; });
  task_ = nullptr;
}

}  // namespace gantry
