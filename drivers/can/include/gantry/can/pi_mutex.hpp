#pragma once
// A mutex with priority inheritance. The in-process bus is shared by the SCHED_FIFO loop, the
// FIFO simulated drives and normal threads (housekeeping, tests): with a plain mutex a normal
// thread preempted while holding it would stall the RT loop for as long as it stays preempted
// (priority inversion). With PTHREAD_PRIO_INHERIT the holder runs at the waiter's priority.

#include <pthread.h>

namespace gantry::can {

class PiMutex {
 public:
  PiMutex() {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    pthread_mutex_init(&mutex_, &attr);
    pthread_mutexattr_destroy(&attr);
  }
  ~PiMutex() { pthread_mutex_destroy(&mutex_); }
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;

  void lock() { pthread_mutex_lock(&mutex_); }
  void unlock() { pthread_mutex_unlock(&mutex_); }
  bool try_lock() { return pthread_mutex_trylock(&mutex_) == 0; }

 private:
  pthread_mutex_t mutex_;
};

}  // namespace gantry::can
