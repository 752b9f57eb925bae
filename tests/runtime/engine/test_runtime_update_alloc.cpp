// The daemon's whole real-time tick, Runtime::update, with everything on: retargeting, the
// safety layer, the CAN sink (simulated bus, recording, simulated motors answering, motors
// enabled), VMC, the viewer's ring, meta and the status hand-over, while the generator worker,
// the status builder and the viewer run beside it. After warm-up the tick's thread must not
// allocate (the threads beside it may: they are counted out). Own executable: it replaces malloc
// (tests/support/malloc_counter.hpp).
#include <gtest/gtest.h>
#include <pthread.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "runtime/engine/runtime.hpp"
#include "runtime/engine/tick_loop.hpp"
#include "tests/support/malloc_counter.hpp"
#include "tests/support/robot_runtime.hpp"

using namespace anim;
using anim::test::AllocationCounter;
using anim::test::kMallocCounting;
using anim::test::kNoMallocCounter;

namespace {

int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

constexpr double kRateHz = 200;
constexpr int64_t kPeriodNs = static_cast<int64_t>(1e9 / kRateHz);

// Ticks on this thread on an absolute grid, as the loop does.
class Ticker {
 public:
  explicit Ticker(engine::Runtime& rt) : rt_(rt), next_(mono_ns()) {}
  engine::TickResult tick(engine::TickOutput& out) {
    next_ += kPeriodNs;
    const timespec ts{static_cast<time_t>(next_ / 1000000000LL),
                      static_cast<long>(next_ % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t now = mono_ns();
    if (now - next_ > kPeriodNs) next_ = now;
    return rt_.update(now, out);
  }

 private:
  engine::Runtime& rt_;
  int64_t next_;
};

struct Totals {
  int published = 0, holding = 0, starting = 0, meta = 0, status = 0, frames = 0;
  int motors_off = 0;
  void add(engine::TickResult r, const engine::TickOutput& o) {
    published += r == engine::TickResult::kPublished;
    holding += r == engine::TickResult::kHolding;
    starting += r == engine::TickResult::kStarting;
    meta += o.meta_sent;
    status += o.status_sent;
    frames += static_cast<int>(o.model_frames);
    motors_off += !o.motors_enabled;
  }
};

std::unique_ptr<test::RobotRuntimeRig> make_rig(const char* tag) {
  auto rig = std::make_unique<test::RobotRuntimeRig>();
  test::RobotRuntimeRig::Options o;
  o.rate_hz = kRateHz;
  o.viewer = true;
  o.tag = tag;
  const Status st = rig->setup(ANIM_SOURCE_DIR, o);
  EXPECT_TRUE(st) << st.message();
  return st ? std::move(rig) : nullptr;
}

}  // namespace

TEST(RuntimeUpdateAlloc, WholeTickWithRobotPathAndCanDoesNotAllocateAfterWarmUp) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  auto rig = make_rig("update-alloc");
  ASSERT_TRUE(rig);
  engine::Runtime& rt = rig->runtime();
  // Status and meta often, so the counted ticks take and send several of each.
  engine::RuntimeParams np = rt.params();
  np.status_period_s = 0.05;
  np.meta_period_s = 0.1;
  ASSERT_TRUE(rt.reload(np));
  ASSERT_TRUE(rt.activate());
  Ticker ticker(rt);
  engine::TickOutput out;
  // Warm-up: bring-up (motor feedback, enable) and every message kind at least once.
  Totals warm;
  int k = 0;
  for (; k < 4000 && (warm.status < 3 || !out.motors_enabled || warm.frames < 30); ++k)
    warm.add(ticker.tick(out), out);
  ASSERT_TRUE(out.motors_enabled) << "motors not enabled after " << k
                                  << " ticks: " << rt.status_line();
  for (int i = 0; i < 200; ++i) warm.add(ticker.tick(out), out);

  Totals t;
  long n = 0;
  {
    AllocationCounter c = AllocationCounter::on_thread(pthread_self());
    for (int i = 0; i < 800; ++i) t.add(ticker.tick(out), out);  // 4 s at 200 Hz
    n = c.stop();
  }
  EXPECT_EQ(n, 0) << "allocations in Runtime::update after warm-up";
  // The counted ticks did the whole job.
  EXPECT_EQ(t.starting, 0);
  EXPECT_GT(t.published + t.holding, 799);
  EXPECT_GT(t.frames, 80) << "model frames on the frame topic (30 fps for 4 s)";
  EXPECT_GE(t.status, 20) << "status messages taken from the builder (every 0.05 s)";
  EXPECT_GE(t.meta, 10);
  EXPECT_EQ(t.motors_off, 0) << rt.status_line();
  const auto ps = rt.publisher_stats();
  EXPECT_EQ(ps.lock_misses, 0u);
  // The sinks took the frames: ZeroMQ, CAN and VMC each counted sends.
  const auto st = rt.status_message();
  ASSERT_EQ(st.sinks.size(), 3u);
  for (const auto& s : st.sinks) EXPECT_GT(s.sent, 800u) << s.name;
  ASSERT_TRUE(st.viewer);
  EXPECT_GT(st.viewer->poses, 800u);
  // deactivate() settles and stops the motors, both by ticks: this thread keeps ticking.
  std::atomic<bool> done{false};
  std::thread d([&] {
    rt.deactivate();
    done = true;
  });
  while (!done.load()) ticker.tick(out);
  d.join();
  EXPECT_FALSE(out.motors_enabled);
  EXPECT_EQ(out.result, engine::TickResult::kHolding) << "settled into a hold";
}

// motiond's loop around the same tick: its thread allocates nothing after warm-up either (the
// sleep, the clocks, the timing histograms), and it fills the status's timing fields.
TEST(RuntimeUpdateAlloc, TickLoopThreadDoesNotAllocateAfterWarmUp) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  auto rig = make_rig("loop-alloc");
  ASSERT_TRUE(rig);
  engine::Runtime& rt = rig->runtime();
  ASSERT_TRUE(rt.activate());
  engine::TickLoop loop(rt);
  loop.start();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (rt.status_line().find("motors on") == std::string::npos &&
         std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(rt.status_line().find("motors on"), std::string::npos) << rt.status_line();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const uint64_t p0 = rt.tick_timing().periods();
  long n = 0;
  {
    AllocationCounter c = AllocationCounter::on_thread(loop.native_handle());
    std::this_thread::sleep_for(std::chrono::seconds(2));
    n = c.stop();
  }
  const uint64_t periods = rt.tick_timing().periods() - p0;
  EXPECT_EQ(n, 0) << "allocations on the tick loop's thread after warm-up";
  EXPECT_GT(periods, 200u) << "the loop ticked while counted";
  const auto ps = rt.publisher_stats();
  EXPECT_GT(ps.work_max_us, 0.0);
  EXPECT_GE(ps.jitter_p99_us, ps.jitter_p50_us);
  EXPECT_FALSE(ps.realtime) << "not requested by the rig";
  EXPECT_TRUE(ps.realtime_error.empty());
  rt.deactivate();
  loop.stop();
}
