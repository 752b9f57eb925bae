// stats() from other threads while the publisher thread ticks: the statistics are the tick's own
// atomics (no lock the tick could wait on), so concurrent readers must see counters that only
// grow and a consistent final picture. Run under ThreadSanitizer by the TSan job in .ci/run.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/publisher.hpp"

using namespace anim::stream;

TEST(PublisherStats, ConcurrentReadersSeeGrowingCountersWhileTheThreadTicks) {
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
  pp.realtime = false;
  Publisher pub(pp, buf);
  std::atomic<uint64_t> consumed{0};
  pub.add_pose_consumer([&](const PoseFrame&) { consumed.fetch_add(1); });
  pub.start();
  std::atomic<bool> done{false};
  std::atomic<int> bad{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      PublisherStats last;
      while (!done.load()) {
        const PublisherStats s = pub.stats();
        if (s.ticks < last.ticks || s.published < last.published ||
            s.model_frames < last.model_frames || s.playhead < last.playhead)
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
  pub.stop();
  EXPECT_EQ(bad.load(), 0) << "a counter went backwards";
  const PublisherStats s = pub.stats();
  EXPECT_GE(s.ticks, 250u);
  EXPECT_EQ(s.published, consumed.load()) << "one pose per published count";
  EXPECT_GT(s.model_frames, 5u);  // 30 fps for >= 0.5 s, less the start
  EXPECT_FALSE(s.realtime) << "not requested";
  EXPECT_TRUE(s.realtime_error.empty());
  EXPECT_GT(s.work_max_us, 0.0);
  EXPECT_GE(s.jitter_p99_us, s.jitter_p50_us);
}
