// SafetyLayer end to end with fake GPIO: fault injection (steps, NaN/inf, frozen generator,
// absurd targets, bursts, e-stop mid-motion, watchdog, size mismatch, GPIO failure), checking
// every frame against the limits and where the state machine ends.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "limit_checker.hpp"
#include "runtime/safety/fake_gpio.hpp"
#include "runtime/safety/safety_layer.hpp"

namespace anim::safety {
namespace {

using testing::LimitChecker;
using testing::make_limits;
using S = SafetyState;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

SafetyParams make_params(std::size_t n = 4) {
  SafetyParams p;
  p.joints = make_limits(n);
  p.rate_hz = 50.0;
  p.watchdog_timeout_s = 0.2;
  p.enable_settle_s = 0.1;
  p.max_stop_time_s = 2.0;
  p.estop_release_debounce_s = 0.05;
  return p;
}

struct Rig {
  SafetyParams params;
  SafetyLayer layer;
  FakeEStopInput estop;
  FakeEnableOutput enable;
  LimitChecker chk;
  double t = 100.0;  // arbitrary monotonic epoch
  SafetyOutput out;
  std::vector<double> last_pos;
  bool was_at_rest = true;

  explicit Rig(SafetyParams p = make_params(), bool pressed_at_start = false)
      : params(p), estop(pressed_at_start), chk(p.joints, 1.0 / p.rate_hz) {
    EXPECT_TRUE(layer.configure(params).is_ok());
    std::vector<double> zero(params.joints.size(), 0.0);
    EXPECT_TRUE(layer.set_positions(zero).is_ok());
    EXPECT_TRUE(enable.open().is_ok());
    layer.attach_io(&estop, &enable);
    chk.start(zero);
    last_pos = zero;
  }
  // One output frame; checks limits, that nothing moves unless motors are enabled, and that
  // the enable output matches the state.
  SafetyOutput frame(const float* targets) {
    t += 1.0 / params.rate_hz;
    out = layer.update(targets, targets ? params.joints.size() : 0, t);
    EXPECT_TRUE(chk.check(out.positions, out.velocities, out.accelerations));
    // With motors disabled nothing may start moving; a motion cut by a category-0 e-stop or a
    // stop timeout keeps decelerating (within the limits) in the notional output.
    if (!out.motors_enabled() && was_at_rest) {
      for (std::size_t i = 0; i < last_pos.size(); ++i) {
        EXPECT_NEAR(out.positions[i], last_pos[i], 1e-9) << "moved while motors disabled";
      }
    }
    was_at_rest = true;
    for (double v : out.velocities) was_at_rest = was_at_rest && std::fabs(v) < 1e-9;
    const bool healthy = out.state == S::kEnabling || out.state == S::kRunning ||
                         (out.state == S::kStopping && out.reason == FaultReason::kNone);
    EXPECT_EQ(enable.level(), healthy) << "enable output in state " << to_string(out.state);
    EXPECT_EQ((out.flags & flags::kSafetyFallback) != 0, false);
    last_pos.assign(out.positions.begin(), out.positions.end());
    return out;
  }
  SafetyOutput frame(std::initializer_list<float> v) {
    std::vector<float> x(v);
    return frame(x.data());
  }
  SafetyOutput frame_all(float v) {
    std::vector<float> x(params.joints.size(), v);
    return frame(x.data());
  }
  void run_until_running(float target = 0.0f) {
    layer.request_enable();
    for (int i = 0; i < 20 && layer.state() != S::kRunning; ++i) frame_all(target);
    ASSERT_EQ(layer.state(), S::kRunning);
  }
};

TEST(SafetyLayer, EnableSequenceHoldsUntilRunning) {
  Rig r;
  EXPECT_FALSE(r.enable.level());
  r.frame_all(0.5f);
  EXPECT_EQ(r.out.state, S::kDisabled);
  EXPECT_FALSE(r.out.motors_enabled());
  r.layer.request_enable();
  r.frame_all(0.5f);
  EXPECT_EQ(r.out.state, S::kEnabling);
  EXPECT_TRUE(r.enable.level());
  EXPECT_EQ(r.out.positions[0], 0.0);  // enabling does not move
  for (int i = 0; i < 10 && r.out.state == S::kEnabling; ++i) r.frame_all(0.5f);
  EXPECT_EQ(r.out.state, S::kRunning);
  for (int i = 0; i < 100; ++i) r.frame_all(0.5f);
  EXPECT_NEAR(r.out.positions[0], 0.5, 1e-6);
  EXPECT_EQ(r.out.state, S::kRunning);
  // Enable output written low at attach, high once; no chatter.
  ASSERT_GE(r.enable.writes().size(), 2u);
  EXPECT_FALSE(r.enable.writes()[0]);
  int edges = 0;
  for (std::size_t i = 1; i < r.enable.writes().size(); ++i)
    edges += r.enable.writes()[i] != r.enable.writes()[i - 1];
  EXPECT_EQ(edges, 1);
}

TEST(SafetyLayer, EStopMidMotionBrakesWithinLimitsAndLatches) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 12; ++i) r.frame_all(0.9f);  // fast motion towards 0.9
  ASSERT_GT(std::fabs(r.out.velocities[0]), 0.5);
  r.estop.set_pressed(true);
  r.frame_all(0.9f);
  EXPECT_EQ(r.out.state, S::kStopping);
  EXPECT_EQ(r.out.reason, FaultReason::kEStop);
  EXPECT_FALSE(r.enable.level());       // dropped in the same frame
  EXPECT_TRUE(r.out.motors_enabled());  // braking trajectory still goes out
  EXPECT_TRUE(r.out.flags & flags::kEStopLatched);
  r.estop.set_pressed(false);  // a bouncing contact must not un-latch it
  for (int i = 0; i < 60 && r.out.state == S::kStopping; ++i) r.frame_all(0.9f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kEStop);
  EXPECT_FALSE(r.out.motors_enabled());
  EXPECT_LT(r.out.positions[0], 0.9 - 0.05);       // it stopped, did not continue to the target
  for (int i = 0; i < 10; ++i) r.frame_all(0.9f);  // faulted: frozen output (checked in frame())
  EXPECT_EQ(r.layer.stats().estop_trips, 1u);
}

TEST(SafetyLayer, EStopCategory0StopsCommandingAtOnce) {
  SafetyParams p = make_params();
  p.estop_category = 0;
  Rig r(p);
  r.run_until_running();
  for (int i = 0; i < 12; ++i) r.frame_all(0.9f);
  r.estop.set_pressed(true);
  r.frame_all(0.9f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_FALSE(r.out.motors_enabled());
  EXPECT_FALSE(r.enable.level());
  for (int i = 0; i < 50; ++i) r.frame_all(0.9f);  // the notional output brakes within limits
  EXPECT_TRUE(r.out.flags & flags::kAtRest);
}

TEST(SafetyLayer, EStopResetNeedsDebouncedRelease) {
  Rig r;
  r.run_until_running();
  r.estop.set_pressed(true);
  r.frame_all(0.0f);
  for (int i = 0; i < 5; ++i) r.frame_all(0.0f);
  ASSERT_EQ(r.out.state, S::kFaulted);
  r.layer.reset();  // still pressed
  r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  r.estop.set_pressed(false);
  r.frame_all(0.0f);
  r.layer.reset();  // released for 1 frame (20 ms) < 50 ms debounce
  r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  for (int i = 0; i < 3; ++i) r.frame_all(0.0f);
  r.layer.reset();
  r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kDisabled);
  EXPECT_FALSE(r.out.flags & flags::kEStopLatched);
  r.run_until_running();
}

TEST(SafetyLayer, EStopAlreadyPressedAtStartFaultsImmediately) {
  Rig r(make_params(), /*pressed_at_start=*/true);
  r.layer.request_enable();
  r.frame_all(0.3f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kEStop);
  EXPECT_FALSE(r.enable.level());
}

TEST(SafetyLayer, WatchdogDeceleratesToHoldAndFaults) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 12; ++i) r.frame_all(-0.9f);
  ASSERT_GT(std::fabs(r.out.velocities[0]), 0.5);
  // Generator dies: no fresh frames. Within the timeout we keep tracking the last target.
  r.frame(nullptr);
  EXPECT_EQ(r.out.state, S::kRunning);
  int frames = 0;
  while (r.out.state == S::kRunning && frames < 50) {
    r.frame(nullptr);
    ++frames;
  }
  EXPECT_EQ(r.out.state, S::kStopping);
  EXPECT_NEAR(frames, 10, 1);  // 0.2 s at 50 Hz
  EXPECT_TRUE(r.out.flags & flags::kWatchdogExpired);
  for (int i = 0; i < 100 && r.out.state == S::kStopping; ++i) r.frame(nullptr);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kWatchdog);
  EXPECT_EQ(r.layer.stats().watchdog_trips, 1u);
  // Fresh frames alone do not resume: reset + enable are needed.
  for (int i = 0; i < 5; ++i) r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  r.layer.reset();
  r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kDisabled);
}

TEST(SafetyLayer, AllNanFramesAreNotFreshAndTripTheWatchdog) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 30 && r.out.state == S::kRunning; ++i) r.frame_all(kNaN);
  EXPECT_EQ(r.out.state, S::kStopping);
  EXPECT_GT(r.layer.stats().nonfinite_targets, 0u);
}

TEST(SafetyLayer, PartlyNonFiniteFramesHoldThoseJoints) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 100; ++i) r.frame({0.4f, kNaN, kInf, -kInf});
  EXPECT_EQ(r.out.state, S::kRunning);
  EXPECT_NEAR(r.out.positions[0], 0.4, 1e-6);
  EXPECT_NEAR(r.out.positions[1], 0.0, 1e-12);
  EXPECT_TRUE(r.out.flags & flags::kNonFiniteTarget);
}

TEST(SafetyLayer, FrozenGeneratorConvergesAndHolds) {
  Rig r;
  r.run_until_running();
  float x = 0;
  for (int i = 0; i < 40; ++i) r.frame_all(x = 0.5f * std::sin(0.1f * float(i)));
  for (int i = 0; i < 100; ++i) r.frame_all(x);  // same frame over and over
  EXPECT_EQ(r.out.state, S::kRunning);
  EXPECT_NEAR(r.out.positions[2], x, 1e-6);
  EXPECT_NEAR(r.out.velocities[2], 0.0, 1e-6);
}

TEST(SafetyLayer, StepsAbsurdTargetsAndBurstsStayWithinLimits) {
  Rig r;
  r.run_until_running();
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  for (int i = 0; i < 50; ++i) r.frame_all(i < 25 ? 0.8f : -0.8f);   // steps
  for (int i = 0; i < 50; ++i) r.frame_all(i % 2 ? 1e30f : -1e30f);  // absurd
  EXPECT_TRUE(r.out.flags & flags::kTargetClamped);
  for (int i = 0; i < 200; ++i) {  // bursts of random frames
    if (i % 40 < 10) {
      r.frame({u(rng), u(rng), u(rng), u(rng)});
    } else {
      r.frame_all(0.1f);
    }
  }
  EXPECT_EQ(r.out.state, S::kRunning);
  EXPECT_GT(r.layer.stats().interventions + r.layer.stats().clamped_targets, 0u);
}

TEST(SafetyLayer, DisableIsANormalStop) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 12; ++i) r.frame_all(0.9f);
  r.layer.request_disable();
  r.frame_all(0.9f);
  EXPECT_EQ(r.out.state, S::kStopping);
  EXPECT_TRUE(r.enable.level());  // healthy stop keeps enable until rest
  for (int i = 0; i < 100 && r.out.state == S::kStopping; ++i) r.frame_all(0.9f);
  EXPECT_EQ(r.out.state, S::kDisabled);
  EXPECT_FALSE(r.enable.level());
}

TEST(SafetyLayer, SizeMismatchIsAFault) {
  Rig r;
  r.run_until_running();
  std::vector<float> three(3, 0.0f);
  r.t += 0.02;
  r.out = r.layer.update(three.data(), three.size(), r.t);
  EXPECT_TRUE(r.out.flags & flags::kSizeMismatch);
  EXPECT_EQ(r.out.state, S::kStopping);
  for (int i = 0; i < 50 && r.out.state == S::kStopping; ++i) r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kConfig);
}

TEST(SafetyLayer, ExternalFaultStops) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 10; ++i) r.frame_all(0.6f);
  r.layer.report_fault();
  r.frame_all(0.6f);
  EXPECT_EQ(r.out.state, S::kStopping);
  for (int i = 0; i < 60 && r.out.state == S::kStopping; ++i) r.frame_all(0.6f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kExternal);
}

TEST(SafetyLayer, GpioWriteFailureIsAFault) {
  Rig r;
  r.enable.set_fail_writes(true);
  r.layer.request_enable();
  r.frame_all(0.0f);  // enabling: the write fails
  for (int i = 0; i < 3; ++i) r.frame_all(0.0f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kGpioError);
}

TEST(SafetyLayer, ReconfigureAndRepositionRefusedWhileEnabled) {
  Rig r;
  r.run_until_running();
  EXPECT_FALSE(r.layer.configure(r.params).is_ok());
  std::vector<double> zero(4, 0.0);
  EXPECT_FALSE(r.layer.set_positions(zero).is_ok());
  std::vector<double> wrong(3, 0.0);
  SafetyLayer other;
  ASSERT_TRUE(other.configure(r.params).is_ok());
  EXPECT_FALSE(other.set_positions(wrong).is_ok());
}

TEST(SafetyLayer, PjViolationCanBeAFault) {
  SafetyParams p = make_params();
  p.monitor_output.reference_per_frame3 = 1e-6;  // absurdly strict
  p.monitor_output.threshold_multiple = 1.0;
  p.monitor_input.reference_per_frame3 = 1e-6;
  p.fault_on_pj_violation = true;
  Rig r(p);
  r.run_until_running();
  for (int i = 0; i < 20 && r.out.state == S::kRunning; ++i) r.frame_all(0.5f);
  EXPECT_TRUE(r.out.flags & flags::kPjViolationOut);
  for (int i = 0; i < 100 && r.out.state == S::kStopping; ++i) r.frame_all(0.5f);
  EXPECT_EQ(r.out.state, S::kFaulted);
  EXPECT_EQ(r.out.reason, FaultReason::kPjViolation);
  EXPECT_GT(r.layer.stats().pj_violations_in, 0u);
}

TEST(SafetyLayer, OutputJerkMonitorReportsPaperUnits) {
  Rig r;
  r.run_until_running();
  for (int i = 0; i < 30; ++i) r.frame_all(0.8f);
  ASSERT_TRUE(r.out.jerk_out.valid);
  // The limiter bounds jerk at 400 rad/s^3 -> 400 * dt^3 rad/frame^3 (+ rounding).
  const double dt = 0.02;
  EXPECT_LE(r.out.jerk_out.pj, 400.0 * dt * dt * dt * (1 + 1e-6));
  EXPECT_NEAR(r.out.jerk_out.pj_physical, r.out.jerk_out.pj / (dt * dt * dt), 1e-6);
}

// Random event storms with fixed seeds: random targets (incl. garbage), enable/disable/reset
// requests, e-stop presses, faults and generator drop-outs. Limits hold every frame (checked
// in Rig::frame), nothing moves while motors are disabled, and the enable output always
// matches the state.
TEST(SafetyLayer, RandomisedEventStorms) {
  int visits[5] = {0, 0, 0, 0, 0};
  for (unsigned seed = 100; seed < 115; ++seed) {
    Rig r;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.5f, 1.5f), e(0.0f, 1.0f);
    std::vector<float> tgt(4, 0.0f);
    bool dead = false;
    for (int f = 0; f < 600; ++f) {
      const float x = e(rng);
      if (x < 0.02f)
        r.layer.request_enable();
      else if (x < 0.025f)
        r.layer.request_disable();
      else if (x < 0.04f)
        r.layer.reset();
      else if (x < 0.045f)
        r.estop.set_pressed(true);
      else if (x < 0.06f)
        r.estop.set_pressed(false);
      else if (x < 0.063f)
        r.layer.report_fault();
      else if (x < 0.07f)
        dead = !dead;
      if (e(rng) < 0.1f) {
        for (auto& t : tgt) t = u(rng);
      }
      if (e(rng) < 0.03f) tgt[f % 4] = kNaN;
      r.frame(dead ? nullptr : tgt.data());
      ++visits[static_cast<int>(r.out.state)];
      if (::testing::Test::HasFailure()) {
        FAIL() << "seed " << seed << " frame " << f;
      }
      if (r.out.flags & flags::kEStopLatched) {
        EXPECT_NE(r.out.state, S::kRunning);
        EXPECT_NE(r.out.state, S::kEnabling);
      }
    }
  }
  // The storm must actually exercise every state, or the checks above prove little.
  for (int s = 0; s < 5; ++s) EXPECT_GT(visits[s], 50) << to_string(static_cast<S>(s));
}

}  // namespace
}  // namespace anim::safety
