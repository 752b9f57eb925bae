#include "runtime/engine/tick_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <cerrno>

#include "runtime/core/clock.hpp"

namespace anim::engine {
TickLoop::TickLoop(Runtime& rt) : rt_(rt) {}

TickLoop::~TickLoop() { stop(); }

void TickLoop::start() {
  if (th_.joinable()) return;
  stop_ = false;
  th_ = std::thread([this] { run(); });
}

void TickLoop::stop() {
  stop_ = true;
  if (th_.joinable()) th_.join();
}

void TickLoop::run() noexcept {
  const stream::PublisherParams& pp = rt_.params().publish;
  stream::TickTiming& timing = rt_.tick_timing();
  if (pp.realtime) {
    sched_param sp{};
    sp.sched_priority = pp.rt_priority;
    timing.set_realtime_result(pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp));
  }
  const int64_t period = timing.period_ns();
  TickOutput out;
  int64_t next = mono_now_ns();
  while (!stop_.load(std::memory_order_relaxed)) {
    next += period;
    const timespec ts{static_cast<time_t>(next / 1000000000LL),
                      static_cast<long>(next % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t woke = mono_now_ns();
    rt_.update(woke, out);
    timing.record(next, woke, mono_now_ns());
    if (woke - next > period) next = woke;  // a long stall: restart the grid, no burst
  }
}

}  // namespace anim::engine
