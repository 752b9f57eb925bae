#include "runtime/stream/tick_timing.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace anim::stream {

TickTiming::TickTiming(double rate_hz)
    : period_ns_(static_cast<int64_t>(1e9 / std::max(rate_hz, 1e-3))) {}

void TickTiming::record(int64_t deadline, int64_t woke, int64_t done) noexcept {
  bump(periods_);
  wake_.add(static_cast<double>(std::max<int64_t>(0, woke - deadline)) / 1000.0);
  work_.add(static_cast<double>(std::max<int64_t>(0, done - woke)) / 1000.0);
  if (last_woke_ns_ != 0) {  // the first period has no interval
    jitter_.add(std::fabs(static_cast<double>(woke - last_woke_ns_ - period_ns_)) / 1000.0);
    if (woke - deadline > period_ns_) bump(late_);
  }
  if (done > deadline + period_ns_) bump(overruns_);
  last_woke_ns_ = woke;
}

void TickTiming::fill(PublisherStats& s) const {
  constexpr auto r = std::memory_order_relaxed;
  s.late_ticks = late_.load(r);
  const int rc = realtime_rc_.load(r);
  s.realtime = rc == 0;
  s.realtime_error.clear();
  if (rc > 0) s.realtime_error = std::string("SCHED_FIFO not permitted: ") + std::strerror(rc);
  const auto jitter = jitter_.snapshot(), wake = wake_.snapshot(), work = work_.snapshot();
  s.jitter_p50_us = jitter.quantile(0.5);
  s.jitter_p99_us = jitter.quantile(0.99);
  s.jitter_max_us = jitter.max_us;
  s.wake_p99_us = wake.quantile(0.99);
  s.wake_max_us = wake.max_us;
  s.work_p99_us = work.quantile(0.99);
  s.work_max_us = work.max_us;
}

}  // namespace anim::stream
