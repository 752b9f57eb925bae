// The publisher's calls run in the daemon's real-time tick (Runtime::update, on a SCHED_FIFO
// thread): after warm-up neither advance()/next_passed_frame() nor the loop's timing record
// (TickTiming) may allocate. The whole tick is tests/runtime/engine/test_runtime_update_alloc.
// Own executable: it replaces malloc (tests/support/malloc_counter.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/publisher.hpp"
#include "runtime/stream/tick_timing.hpp"
#include "tests/support/malloc_counter.hpp"

using namespace anim::stream;
using anim::test::AllocationCounter;
using anim::test::kMallocCounting;
using anim::test::kNoMallocCounter;

namespace {
constexpr int kJoints = 22;

void fill(CommittedBuffer& buf, int frames) {
  std::vector<ModelFrame> v(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) {
    auto& f = v[static_cast<size_t>(i)];
    f.index = i;
    f.segment_id = 1 + static_cast<uint64_t>(i / 100);  // segment boundaries: text changes
    f.joints.assign(kJoints * 3, std::sin(0.1f * static_cast<float>(i)));
    f.root_yaw = 0.01 * i;
  }
  for (uint64_t id = 1; id <= static_cast<uint64_t>(frames / 100 + 1); ++id)
    buf.register_segment(
        id, "segment text long enough not to fit the small-string buffer " + std::to_string(id));
  buf.append(v);
}
}  // namespace

TEST(PublisherAlloc, TickDoesNotAllocateAfterWarmUp) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  CommittedBuffer buf(kJoints);
  fill(buf, 2000);
  PublisherParams pp;
  pp.rate_hz = 50;
  Publisher pub(pp, buf);
  uint64_t poses = 0, frames = 0, texts = 0;
  // settle() stamps CLOCK_MONOTONIC (steady_clock on Linux): the driven clock starts there.
  int64_t t = std::chrono::duration_cast<std::chrono::nanoseconds>(
                  std::chrono::steady_clock::now().time_since_epoch())
                  .count();
  auto ticks = [&](int n) {
    for (int i = 0; i < n; ++i) {
      t += 20'000'000;
      // The daemon's calls (Runtime::update), not the callback adapter.
      if (const PoseFrame* f = pub.advance(t, t)) {
        ++poses;
        if (f->segment_text) texts += f->segment_text->size() > 0;
      }
      while (pub.next_passed_frame() != nullptr) ++frames;
    }
  };
  ticks(20);  // warm-up
  long n = 0;
  {
    AllocationCounter c;
    ticks(1500);  // 900 model frames: crosses segment boundaries
    pub.settle(0.2);
    ticks(50);  // settling into a hold
    n = c.stop();
  }
  EXPECT_EQ(n, 0) << "allocations in Publisher::advance/next_passed_frame after warm-up";
  EXPECT_GT(poses, 1500u);
  EXPECT_GT(frames, 800u);
  EXPECT_GT(texts, 1500u);
  const auto st = pub.stats();
  EXPECT_TRUE(st.settled);
  EXPECT_EQ(st.lock_misses, 0u);
}

TEST(PublisherAlloc, TickTimingRecordDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  TickTiming timing(200);
  const int64_t period = timing.period_ns();
  int64_t deadline = 1'000'000'000;
  long n = 0;
  {
    AllocationCounter c;
    for (int i = 0; i < 5000; ++i) {
      deadline += period;
      // Wake-ups up to 2 periods late (some restart the grid), work up to 1.5 periods.
      const int64_t woke = deadline + (i % 7) * period / 3;
      timing.record(deadline, woke, woke + (i % 5) * period * 3 / 8);
    }
    n = c.stop();
  }
  EXPECT_EQ(n, 0) << "allocations in TickTiming::record";
  EXPECT_EQ(timing.periods(), 5000u);
  EXPECT_GT(timing.overruns(), 0u);
  PublisherStats s;
  timing.fill(s);
  EXPECT_GT(s.late_ticks, 0u);
  EXPECT_GT(s.work_max_us, s.work_p99_us * 0.5);
}
