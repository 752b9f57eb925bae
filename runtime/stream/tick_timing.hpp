#pragma once
// Timing of the loop that calls the real-time tick (engine::TickLoop): per period the scheduled
// deadline, the wake-up and the end of the tick's work. Kept as single-writer atomics and
// lock-free histograms (TimingHistogram) so a status request never makes the tick wait; the
// quantiles are computed on the reader's copy.
//
//   jitter  |interval between wake-ups - period|      (what a subscriber sees)
//   wake    wake-up - deadline                        (scheduling: OS, hypervisor, other threads)
//   work    end of the tick - wake-up                 (the tick's own work)
//   late    wake-ups more than one period after their deadline (the loop restarts its grid)
//   overrun ticks that ended after the next deadline (the tick did not fit its period)
#include <atomic>
#include <cstdint>
#include <string>

#include "runtime/stream/publisher.hpp"
#include "runtime/stream/timing_histogram.hpp"

namespace anim::stream {

class TickTiming {
 public:
  explicit TickTiming(double rate_hz);
  int64_t period_ns() const { return period_ns_; }
  // The loop thread's SCHED_FIFO request: 0 granted, else its errno. Loop thread, before ticking.
  void set_realtime_result(int rc) noexcept { realtime_rc_.store(rc, std::memory_order_relaxed); }
  // One period (CLOCK_MONOTONIC ns). Single writer (the loop thread), wait-free, no allocation.
  void record(int64_t deadline_ns, int64_t woke_ns, int64_t done_ns) noexcept;
  // Any thread: the timing fields of the status's publisher section (late_ticks, realtime,
  // realtime_error, jitter_*, wake_*, work_*). Allocates (histogram copies).
  void fill(PublisherStats& s) const;
  uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  uint64_t periods() const noexcept { return periods_.load(std::memory_order_relaxed); }

 private:
  static void bump(std::atomic<uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  int64_t period_ns_;
  int64_t last_woke_ns_ = 0;  // loop thread only
  std::atomic<uint64_t> periods_{0}, late_{0}, overruns_{0};
  // -1 not asked (yet), 0 granted, else the errno of pthread_setschedparam.
  std::atomic<int> realtime_rc_{-1};
  TimingHistogram jitter_, wake_, work_;
};

}  // namespace anim::stream
