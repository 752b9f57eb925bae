// The one motor bring-up (runtime/robot/bringup.hpp) that motiond's robot path and both replays
// run: nothing starts while a motor is silent, the limiter starts at the measured positions
// (joints without a motor at the first target), enable only when asked, the wait times out, and
// the blocking wait of the replays returns when the motors answer, times out or is stopped.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <vector>

#include "runtime/robot/bringup.hpp"
#include "runtime/safety/fake_gpio.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "tests/runtime/safety/limit_checker.hpp"

namespace anim::robot {
namespace {

// Joints 0 and 1 have motors, joint 2 has none.
struct FakeFeedback final : MotorFeedback {
  std::vector<char> motor{1, 1, 0};
  std::vector<char> replied{0, 0, 0};
  std::vector<double> q{0.3, -0.2, 0.9};
  std::size_t size() const noexcept override { return motor.size(); }
  bool has_motor(std::size_t j) const noexcept override { return motor[j] != 0; }
  bool position(std::size_t j, double* out) const noexcept override {
    if (!motor[j] || !replied[j]) return false;
    *out = q[j];
    return true;
  }
};

struct Layer {
  safety::SafetyLayer layer;
  safety::FakeEStopInput estop;
  safety::FakeEnableOutput enable;
  explicit Layer(std::size_t n = 3) {
    safety::SafetyParams p;
    p.joints = safety::testing::make_limits(n);
    p.rate_hz = 50.0;
    EXPECT_TRUE(layer.configure(p).is_ok());
    EXPECT_TRUE(estop.open().is_ok());
    EXPECT_TRUE(enable.open().is_ok());
    layer.attach_io(&estop, &enable);
  }
  // Where the limiter stands (a frame without targets holds it).
  std::vector<double> positions() {
    const auto out = layer.update(static_cast<const double*>(nullptr), 0, t += 0.02);
    return {out.positions.begin(), out.positions.end()};
  }
  double t = 10.0;
};

TEST(BringUp, WaitsForEveryMotorThenStartsAtTheMeasuredPositions) {
  Layer l;
  FakeFeedback fb;
  BringUp b;
  b.configure(3, -1);
  const std::vector<double> targets{0.1, 0.1, 0.5};
  fb.replied[0] = 1;  // joint 1's motor is still silent
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 0, true), BringUp::Phase::kWaiting);
  EXPECT_EQ(b.missing().count, 1);
  EXPECT_EQ(b.missing().first, 1);
  EXPECT_EQ(missing_feedback(fb).count, 1);
  for (double p : l.positions()) EXPECT_DOUBLE_EQ(p, 0.0);  // not moved to any start
  fb.replied[1] = 1;
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 1, true), BringUp::Phase::kStarted);
  EXPECT_TRUE(b.started());
  EXPECT_EQ(b.missing().count, 0);
  EXPECT_EQ(b.from_feedback(), 2u);
  const auto p = l.positions();
  ASSERT_EQ(p.size(), 3u);
  EXPECT_DOUBLE_EQ(p[0], 0.3);  // measured
  EXPECT_DOUBLE_EQ(p[1], -0.2);
  EXPECT_DOUBLE_EQ(p[2], 0.5);  // no motor: the first target
  // Started once: later frames change nothing.
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 2, true), BringUp::Phase::kStarted);
}

TEST(BringUp, RequestsEnableOnlyWhenAllowed) {
  for (const bool enable : {false, true}) {
    Layer l;
    FakeFeedback fb;
    fb.replied = {1, 1, 0};
    BringUp b;
    b.configure(3, -1);
    const std::vector<double> targets{0.3, -0.2, 0.9};
    ASSERT_EQ(b.try_start(l.layer, fb, targets.data(), 0, enable), BringUp::Phase::kStarted);
    const auto out = l.layer.update(targets.data(), targets.size(), l.t += 0.02);
    EXPECT_EQ(out.state != safety::SafetyState::kDisabled, enable) << "enable=" << enable;
  }
}

TEST(BringUp, NoFrameDoesNothing) {
  Layer l;
  FakeFeedback fb;
  fb.replied = {1, 1, 0};
  BringUp b;
  b.configure(3, 0);  // would time out at once if the frame counted
  EXPECT_EQ(b.try_start(l.layer, fb, nullptr, 5, true), BringUp::Phase::kWaiting);
  EXPECT_FALSE(b.started());
}

TEST(BringUp, GivesUpAfterTheWaitFromTheFirstSilentFrame) {
  Layer l;
  FakeFeedback fb;
  BringUp b;
  b.configure(3, 1000);
  const std::vector<double> targets{0.0, 0.0, 0.0};
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 5000, true), BringUp::Phase::kWaiting);
  EXPECT_EQ(b.missing().count, 2);
  EXPECT_EQ(b.missing().first, 0);
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 5999, true), BringUp::Phase::kWaiting);
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 6000, true), BringUp::Phase::kTimedOut);
  fb.replied = {1, 1, 0};  // too late: the run stays without motors
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 6001, true), BringUp::Phase::kTimedOut);
  EXPECT_FALSE(b.started());
}

TEST(BringUp, AFailedStartIsReportedAndRetried) {
  Layer l(4);  // the layer holds 4 joints, the bring-up 3: set_positions refuses
  FakeFeedback fb;
  fb.replied = {1, 1, 0};
  BringUp b;
  b.configure(3, -1);
  const std::vector<double> targets{0.0, 0.0, 0.0};
  Status err;
  EXPECT_EQ(b.try_start(l.layer, fb, targets.data(), 0, true, &err), BringUp::Phase::kWaiting);
  EXPECT_FALSE(err.is_ok());
  EXPECT_NE(err.message().find("3 values for 4 joints"), std::string::npos) << err.message();
}

TEST(WaitForFeedback, ReturnsWhenTheMotorsAnswerTimesOutOrStops) {
  FakeFeedback fb;
  int polls = 0;
  EXPECT_TRUE(wait_for_feedback(
      fb,
      [&] {
        if (++polls == 3) fb.replied = {1, 1, 0};
      },
      5000, 100, nullptr));
  EXPECT_EQ(polls, 3);

  FakeFeedback silent;
  EXPECT_FALSE(wait_for_feedback(
      silent, [] {}, 20, 1000, nullptr));
  std::atomic<bool> stop{true};
  int stopped_polls = 0;
  EXPECT_FALSE(wait_for_feedback(
      silent, [&] { ++stopped_polls; }, 5000, 1000, &stop));
  EXPECT_EQ(stopped_polls, 0);

  FakeFeedback ready;
  ready.replied = {1, 1, 0};
  EXPECT_TRUE(wait_for_feedback(
      ready, [] { FAIL() << "no poll needed"; }, 0, 0, nullptr));
}

}  // namespace
}  // namespace anim::robot
