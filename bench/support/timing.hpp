#pragma once
// What the timing benchmarks share (bench/stream: bench_tick, bench_runtime_tick,
// bench_viewer_push): sleeping to an absolute CLOCK_MONOTONIC grid, as the daemon's loop does,
// SCHED_FIFO when permitted, and the mean and quantiles they print.
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <vector>

#include "runtime/core/clock.hpp"

namespace anim::bench {

// Sleeps until t_ns on CLOCK_MONOTONIC (absolute, so the grid does not drift).
inline void sleep_until_ns(int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1000000000LL), static_cast<long>(t_ns % 1000000000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The calling thread to SCHED_FIFO at `priority`; false when not permitted (it stays as it was).
inline bool try_sched_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

// A period grid from now: wait() sleeps to the next point; after an overrun of more than a
// period the grid restarts from now instead of firing a burst to catch up.
class PeriodicGrid {
 public:
  explicit PeriodicGrid(double rate_hz)
      : period_(static_cast<int64_t>(1e9 / rate_hz)), next_(mono_now_ns()) {}
  void wait() {
    next_ += period_;
    sleep_until_ns(next_);
  }
  void resync_if_late() {
    if (mono_now_ns() > next_ + period_) next_ = mono_now_ns();
  }

 private:
  int64_t period_;
  int64_t next_;
};

// The q-quantile (0..1) of v: the smallest value with at least q of the values at or below it.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

inline double mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  return m / static_cast<double>(std::max<size_t>(1, v.size()));
}

}  // namespace anim::bench
