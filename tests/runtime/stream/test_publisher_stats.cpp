// stats() and the loop's timing from other threads while a thread ticks: the statistics are the
// tick's own atomics and lock-free histograms (no lock the tick could wait on), so concurrent
// readers must see counters that only grow and a consistent final picture. Run under
// ThreadSanitizer by the TSan job in .ci/run.
#include <gtest/gtest.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "runtime/core/clock.hpp"
#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/publisher.hpp"
#include "runtime/stream/tick_timing.hpp"

using namespace anim::stream;

TEST(PublisherStats, ConcurrentReadersSeeGrowingCountersWhileAThreadTicks) {
  constexpr int kJoints = 4;
  CommittedBuffer buf(kJoints);
  std::vector<ModelFrame> frames(400);
  for (int i = 0; i < 400; ++i) {
    frames[static_cast<size_t>(i)].index = i;
    frames[static_cast<size_t>(i)].joints.assign(kJoints * 3, 0.01f * static_cast<float>(i));
  }
  buf.append(frames);
  PublisherParams pp;
  pp.rate_hz = 500;
  Publisher pub(pp, buf);
  TickTiming timing(pp.rate_hz);
  std::atomic<uint64_t> poses{0}, passed{0};
  std::atomic<bool> done{false};
  // A loop like engine::TickLoop (no Runtime here): absolute grid, tick, timing record.
  std::thread ticker([&] {
    int64_t next = anim::mono_now_ns();
    while (!done.load()) {
      next += timing.period_ns();
      const timespec ts{static_cast<time_t>(next / 1000000000LL),
                        static_cast<long>(next % 1000000000LL)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      const int64_t woke = anim::mono_now_ns();
      if (pub.advance(woke, woke)) poses.fetch_add(1);
      while (pub.next_passed_frame() != nullptr) passed.fetch_add(1);
      timing.record(next, woke, anim::mono_now_ns());
      if (woke - next > timing.period_ns()) next = woke;
    }
  });
  std::atomic<int> bad{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      PublisherStats last;
      while (!done.load()) {
        PublisherStats s = pub.stats();
        timing.fill(s);
        if (s.ticks < last.ticks || s.published < last.published ||
            s.model_frames < last.model_frames || s.playhead < last.playhead ||
            s.late_ticks < last.late_ticks || s.work_max_us < last.work_max_us)
          bad.fetch_add(1);
        last = s;
        std::this_thread::yield();  // leave the (non-RT here) ticker a core on small machines
      }
    });
  // 250 ticks (0.5 s at 500 Hz), however slowly a sanitizer build runs.
  const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (pub.stats().ticks < 250 && std::chrono::steady_clock::now() < limit)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  done = true;
  for (auto& t : readers) t.join();
  ticker.join();
  EXPECT_EQ(bad.load(), 0) << "a counter went backwards";
  PublisherStats s = pub.stats();
  timing.fill(s);
  EXPECT_GE(s.ticks, 250u);
  EXPECT_EQ(s.published, poses.load()) << "one pose per published count";
  EXPECT_EQ(s.model_frames, passed.load());
  EXPECT_GT(s.model_frames, 5u);  // 30 fps for >= 0.5 s, less the start
  EXPECT_EQ(timing.periods(), s.ticks);
  EXPECT_FALSE(s.realtime) << "not requested";
  EXPECT_TRUE(s.realtime_error.empty());
  EXPECT_GT(s.work_max_us, 0.0);
  EXPECT_GE(s.jitter_p99_us, s.jitter_p50_us);
}
