#pragma once
// How core/ spreads independent work over threads without owning any: the caller passes an
// Executor (PlanOptions::executor), or none, and core runs everything on the calling thread.
// Work handed to an executor is a set of independent tasks, each writing only its own outputs,
// and every result is combined afterwards in index order on the calling thread, so a result
// never depends on the number of threads or on which thread ran which task.

#include <functional>

namespace gantry {

class Executor {
 public:
  virtual ~Executor() = default;
  // Runs task(i) for every i in [0, count), possibly several at once, and returns when all have
  // finished. Tasks must not depend on each other.
  virtual void parallel_for(int count, const std::function<void(int)>& task) = 0;
  // Threads that may run tasks at once (the calling thread included).
  virtual int concurrency() const = 0;
};

}  // namespace gantry
