#pragma once
// A fixed pool of worker threads as an Executor (executor.hpp). The only part of core/ that
// creates threads; core's computations never create one themselves: a caller (gantryctl,
// gantryd's planner thread, a benchmark) makes a pool and passes it in PlanOptions::executor.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "gantry/executor.hpp"

namespace gantry {

class ThreadPool final : public Executor {
 public:
  // `threads` running tasks at once, the calling thread of parallel_for() included (so
  // threads - 1 workers); 0 = std::thread::hardware_concurrency().
  explicit ThreadPool(int threads = 0);
  ~ThreadPool() override;
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  void parallel_for(int count, const std::function<void(int)>& task) override;
  int concurrency() const override { return static_cast<int>(workers_.size()) + 1; }

 private:
  void work();
  // Takes indices of the current batch until none is left; returns how many it ran.
  int run_batch();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* task_ = nullptr;  // the current batch, under mutex_
  int count_ = 0, next_ = 0, finished_ = 0;
  std::uint64_t batch_ = 0;
  bool quit_ = false;
  std::mutex call_;  // one parallel_for at a time
};

}  // namespace gantry
