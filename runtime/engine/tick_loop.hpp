#pragma once
// motiond's real-time loop: one thread, SCHED_FIFO at [publish] rt_priority when [publish]
// realtime asks and the system permits (else normal scheduling; the status's
// publisher.realtime/realtime_error say which), that sleeps to an absolute grid of periods of
// [publish] rate_hz and calls Runtime::update once per period. It owns the period and the
// deadline bookkeeping: each period's deadline, wake-up and end of work go to the Runtime's
// stream::TickTiming (jitter, late wake-ups, overruns: ticks that ended past the next deadline).
// After a wake-up more than a period late it restarts the grid at that wake-up instead of
// bursting to catch up.
//
// The loop itself allocates nothing after start() (clock_nanosleep, clock_gettime, atomics).
// Lifecycle: start() after Runtime::activate(); stop() after Runtime::deactivate() (which needs
// the ticks to settle and stop the motors); destroy the loop before the Runtime.
#include <pthread.h>

#include <atomic>
#include <thread>

#include "runtime/engine/runtime.hpp"

namespace anim::engine {

class TickLoop {
 public:
  explicit TickLoop(Runtime& rt);
  ~TickLoop();
  TickLoop(const TickLoop&) = delete;
  TickLoop& operator=(const TickLoop&) = delete;

  void start();
  void stop();  // joins the thread; idempotent
  bool running() const { return th_.joinable(); }
  // The loop's thread (tests count its allocations); valid while running().
  pthread_t native_handle() { return th_.native_handle(); }

 private:
  void run() noexcept;

  Runtime& rt_;
  std::thread th_;
  std::atomic<bool> stop_{false};
};

}  // namespace anim::engine
