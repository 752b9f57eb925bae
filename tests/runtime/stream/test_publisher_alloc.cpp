// The publisher thread is SCHED_FIFO in the daemon: after warm-up neither tick() nor the thread's
// loop (sleep, timing histograms, statistics) may allocate. Own executable: it replaces malloc
// (tests/support/malloc_counter.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/publisher.hpp"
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
  pub.add_pose_consumer([&](const PoseFrame& f) {
    ++poses;
    if (f.segment_text) texts += f.segment_text->size() > 0;
  });
  pub.add_frame_consumer(
      [&](const ModelFrame&, const std::shared_ptr<const std::string>&) { ++frames; });
  // settle() stamps CLOCK_MONOTONIC (steady_clock on Linux): the driven clock starts there.
  int64_t t = std::chrono::duration_cast<std::chrono::nanoseconds>(
                  std::chrono::steady_clock::now().time_since_epoch())
                  .count();
  auto ticks = [&](int n) {
    for (int i = 0; i < n; ++i) {
      t += 20'000'000;
      pub.tick(t, t);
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
  EXPECT_EQ(n, 0) << "allocations in Publisher::tick after warm-up";
  EXPECT_GT(poses, 1500u);
  EXPECT_GT(frames, 800u);
  EXPECT_GT(texts, 1500u);
  const auto st = pub.stats();
  EXPECT_TRUE(st.settled);
  EXPECT_EQ(st.lock_misses, 0u);
}

TEST(PublisherAlloc, PublisherThreadDoesNotAllocateAfterWarmUp) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  CommittedBuffer buf(kJoints);
  fill(buf, 3000);
  PublisherParams pp;
  pp.rate_hz = 200;
  pp.realtime = false;
  Publisher pub(pp, buf);
  std::atomic<uint64_t> poses{0};
  pub.add_pose_consumer([&](const PoseFrame&) { poses.fetch_add(1); });
  pub.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // warm-up
  long n = 0;
  uint64_t during = 0;
  {
    const uint64_t p0 = poses.load();
    AllocationCounter c;
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    n = c.stop();
    during = poses.load() - p0;
  }
  pub.stop();
  EXPECT_EQ(n, 0) << "allocations on the publisher thread after warm-up";
  EXPECT_GT(during, 40u) << "the thread ticked while counted";
  EXPECT_GT(pub.stats().ticks, 60u);
}
