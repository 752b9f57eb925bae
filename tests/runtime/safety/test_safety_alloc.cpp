// SafetyLayer::update runs once per tick on the daemon's SCHED_FIFO publisher thread
// (runtime/engine/robot_path.cpp), where a malloc can block on the allocator's lock or fault in
// fresh pages: after configure() it must not allocate on any path a tick can take (enable,
// tracking, clamped and non-finite targets, stale frames, the watchdog, an e-stop and its release).
// Own executable: it replaces malloc (tests/support/malloc_counter.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "limit_checker.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "tests/support/malloc_counter.hpp"

namespace anim::safety {
namespace {

using test::AllocationCounter;
using test::kMallocCounting;
using test::kNoMallocCounter;

// The test fakes record every write in a vector; these keep only the level.
class LevelEStop final : public EStopInput {
 public:
  Status open() override { return Status::ok(); }
  bool stop_requested() noexcept override { return pressed; }
  std::string describe() const override { return "test e-stop"; }
  bool pressed = false;
};
class LevelEnable final : public EnableOutput {
 public:
  Status open() override { return Status::ok(); }
  bool set(bool enabled) noexcept override {
    level = enabled;
    return true;
  }
  std::string describe() const override { return "test enable"; }
  bool level = false;
};

TEST(SafetyAlloc, CounterSeesNew) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  volatile std::size_t n = 64;
  AllocationCounter c;
  {
    std::vector<double> v(n);
    test::escape(v.data());
  }
  EXPECT_EQ(c.stop(), 1);
}

TEST(SafetyAlloc, UpdateDoesNotAllocateOnAnyTickPath) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  constexpr std::size_t kJoints = 29;  // a Unitree G1
  SafetyParams p;
  p.joints = testing::make_limits(kJoints);
  p.rate_hz = 50.0;
  p.watchdog_timeout_s = 0.2;
  p.enable_settle_s = 0.1;
  p.max_stop_time_s = 2.0;
  p.estop_release_debounce_s = 0.05;
  SafetyLayer layer;
  ASSERT_TRUE(layer.configure(p).is_ok());
  ASSERT_TRUE(layer.set_positions(std::vector<double>(kJoints, 0.0)).is_ok());
  LevelEStop estop;
  LevelEnable enable;
  layer.attach_io(&estop, &enable);

  std::vector<float> targets(kJoints, 0.f), wild(kJoints, 5.f);
  wild[3] = std::numeric_limits<float>::quiet_NaN();
  wild[4] = std::numeric_limits<float>::infinity();
  std::vector<double> dtargets(kJoints, 0.2);
  double t = 100.0;
  int running = 0, estopped = 0, faulted_or_stopped = 0;
  auto tick = [&](const float* x) {
    t += 1.0 / p.rate_hz;
    const SafetyOutput o = layer.update(x, x ? kJoints : 0, t);
    if (o.state == SafetyState::kRunning) ++running;
    if (o.flags & flags::kEStopLatched) ++estopped;
    if (o.state != SafetyState::kRunning && o.state != SafetyState::kEnabling) ++faulted_or_stopped;
  };
  auto motion = [&](int frames, int phase) {
    for (int i = 0; i < frames; ++i) {
      for (std::size_t j = 0; j < kJoints; ++j)
        targets[j] = 0.6f * std::sin(0.1f * static_cast<float>(i + phase) + static_cast<float>(j));
      tick(targets.data());
    }
  };
  // Warm-up: one pass over the same paths as the counted run.
  auto scenario = [&](int phase) {
    layer.request_enable();
    motion(100, phase);
    tick(wild.data());                          // clamped and non-finite targets
    for (int i = 0; i < 5; ++i) tick(nullptr);  // stale frames, within the watchdog
    t += 1.0 / p.rate_hz;
    layer.update(dtargets.data(), kJoints, t);  // the double overload
    motion(20, phase);
    estop.pressed = true;  // e-stop mid-motion, then its release
    motion(30, phase);
    estop.pressed = false;
    motion(30, phase);
    layer.reset();
    motion(5, phase);  // reset first (to disabled), then enable
    layer.request_enable();
    motion(30, phase);
    for (int i = 0; i < 20; ++i) tick(nullptr);  // the watchdog trips
    layer.reset();
    motion(5, phase);
    layer.request_enable();
    motion(30, phase);
    layer.request_disable();
    motion(150, phase);  // brake to a stop
  };
  scenario(0);
  running = estopped = faulted_or_stopped = 0;
  long n = 0;
  {
    AllocationCounter c;
    scenario(7);
    n = c.stop();
  }
  EXPECT_EQ(n, 0) << "allocations in SafetyLayer::update after warm-up";
  // The counted run went where it was meant to (a run that never enabled would prove little).
  EXPECT_GT(running, 50);
  EXPECT_GT(estopped, 0);
  EXPECT_GT(faulted_or_stopped, 0);
  EXPECT_GT(layer.stats().watchdog_trips, 0u);
  EXPECT_GT(layer.stats().nonfinite_targets, 0u);
}

}  // namespace
}  // namespace anim::safety
