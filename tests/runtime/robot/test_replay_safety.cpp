// Log replay through the safety layer as the motors see it: simulated motors answer on the
// simulated bus and record every command with the sender's send time. Checks that the limits
// hold in real time at --speed 4, with -t and with uneven gaps in the recording (the limiter's
// step must be the real spacing of the cycles), that the limiter starts where the motors are,
// the e-stop (GPIO / fake), and how feed-forward torque from the file is bounded.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>

#include "runtime/robot/can_replay.hpp"
#include "runtime/safety/fake_gpio.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "tests/runtime/robot/replay_rig.hpp"

using namespace anim::transports::can;
using namespace anim::robot;
using anim::test::MotorRig;

namespace {

constexpr double kVmax = 2.0, kAmax = 20.0, kJmax = 1000.0;

// Small position range (+-2 rad) so that one quantisation step (6e-5 rad) is small against the
// per-step limits at 5 ms; that is what lets accelerations and jerks be read from the wire.
const char* kRobot = R"(
[models.m]
p = 2.0
v = 20.0
t = 10.0
[defaults]
model = "m"
kp = 20
kd = 1
[[joints]]
name = "a"
id = 1
[[joints]]
name = "b"
id = 2
)";

std::string safety_toml(double rate_hz, const std::string& extra = "") {
  return "[safety]\nrate_hz = " + std::to_string(rate_hz) +
         "\njoint_order = [\"a\", \"b\"]\nenable_settle_s = 0.05\n"
         "[safety.default_limits]\nmin_position = -1.5\nmax_position = 1.5\n"
         "max_velocity = 2.0\nmax_acceleration = 20.0\nmax_jerk = 1000.0\n" +
         extra;
}

// One command cycle per entry of `gaps_ms` (the gap before it); joint a follows target(k),
// joint b stays at 0; feed-forward torque t_ff on both.
std::vector<LogEntry> make_log(const RobotCanConfig& cfg, const std::vector<double>& gaps_ms,
                               const std::function<float(int)>& target, float t_ff = 0.f) {
  std::vector<LogEntry> log;
  std::int64_t t = 1'700'000'000'000'000'000LL;
  for (std::size_t k = 0; k < gaps_ms.size(); ++k) {
    t += static_cast<std::int64_t>(gaps_ms[k] * 1e6);
    for (std::uint32_t id = 1; id <= 2; ++id) {
      LogEntry e;
      e.t_ns = t + id * 100'000;
      e.iface = "robot";
      const float p = id == 1 ? target(static_cast<int>(k)) : 0.f;
      e.frame = encode_command(id, {p, 0.f, 20.f, 1.f, t_ff}, cfg.joints[id - 1].ranges).frame;
      log.push_back(e);
    }
  }
  return log;
}

// Joint a: at 0 for 10 cycles, then a step to 1.2 rad, which the limiter turns into a jerk-,
// acceleration- and velocity-limited move (all three limits are reached).
float step_target(int k) { return k >= 10 ? 1.2f : 0.f; }

struct Cmd {
  std::int64_t t = 0;
  MitCommand c;
};

// Commands for one motor that it executes (kp > 0; damping commands have kp = 0).
std::vector<Cmd> motion_commands(const MotorRig& rig, const CanJointConfig& j) {
  std::vector<Cmd> out;
  for (const auto& r : rig.received()) {
    if (r.frame.arbitration_id() != j.can_id || as_special(r.frame)) continue;
    const auto c = decode_command(r.frame, j.ranges);
    if (c && c->kp > 0.f) out.push_back({r.t_sent_ns, *c});
  }
  return out;
}

// Velocity, acceleration and jerk of consecutive commands as backward differences over the
// median spacing measured on the bus, and a velocity over `window` cycles on the actual send
// times (robust to the jitter of single sends, which the differences above would amplify).
struct Motion {
  std::size_t n = 0;
  double dt = 0, v = 0, a = 0, j = 0, v_window = 0;
};

Motion measure(const std::vector<Cmd>& c, std::size_t window) {
  Motion m;
  m.n = c.size();
  if (c.size() < 4) return m;
  std::vector<double> gaps;
  for (std::size_t k = 1; k < c.size(); ++k)
    gaps.push_back(static_cast<double>(c[k].t - c[k - 1].t) * 1e-9);
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2),
                   gaps.end());
  m.dt = gaps[gaps.size() / 2];
  auto p = [&](std::size_t k) { return static_cast<double>(c[k].c.p); };
  for (std::size_t k = 3; k < c.size(); ++k) {
    const double d1 = p(k) - p(k - 1), d2 = p(k - 1) - p(k - 2), d3 = p(k - 2) - p(k - 3);
    m.v = std::max(m.v, std::abs(d1) / m.dt);
    m.a = std::max(m.a, std::abs(d1 - d2) / (m.dt * m.dt));
    m.j = std::max(m.j, std::abs(d1 - 2 * d2 + d3) / (m.dt * m.dt * m.dt));
  }
  for (std::size_t k = 0; k + window < c.size(); ++k)
    m.v_window = std::max(m.v_window, std::abs(p(k + window) - p(k)) /
                                          (static_cast<double>(c[k + window].t - c[k].t) * 1e-9));
  return m;
}

// The limits as the motors see them, plus the MIT position quantisation (truncation: < 1 step
// per value) and 2 % for the float conversions.
void expect_within_limits(const Motion& m, const CanJointConfig& j, std::size_t window) {
  const double q = quantum(j.ranges.p_min, j.ranges.p_max, 16), h = m.dt;
  ASSERT_GT(m.n, 20u);
  EXPECT_LE(m.v, kVmax * 1.02 + 2 * q / h) << "velocity over dt " << h;
  EXPECT_LE(m.a, kAmax * 1.02 + 4 * q / (h * h)) << "acceleration over dt " << h;
  EXPECT_LE(m.j, kJmax * 1.02 + 8 * q / (h * h * h)) << "jerk over dt " << h;
  // A window whose first frame left up to half a step late is up to 1 / (2 window) shorter.
  EXPECT_LE(m.v_window, kVmax * (1.0 + 1.0 / static_cast<double>(window)) +
                            2 * q / (static_cast<double>(window) * h))
      << "velocity over " << window << " cycles of real time";
}

struct ReplaySafety : ::testing::Test {
  std::string dir;
  RobotCanConfig cfg;
  void SetUp() override {
    dir = (std::filesystem::temp_directory_path() /
           ("anim_replay_safety_" + std::to_string(::getpid())))
              .string();
    std::filesystem::create_directories(dir);
    auto c = parse_robot_can_config(kRobot, "mem.toml");
    ASSERT_TRUE(c) << c.message();
    cfg = *c;
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::string spec(const std::string& name) { return "sim:" + name + "?dir=" + dir; }
  static void configure(anim::safety::SafetyLayer& s, double rate_hz,
                        const std::string& extra = "") {
    auto p = anim::safety::parse_safety_config(safety_toml(rate_hz, extra), "safety.toml");
    ASSERT_TRUE(p) << p.message();
    ASSERT_TRUE(s.configure(*p)) << "rate " << rate_hz;
  }
  ReplayOptions options(const std::string& bus, anim::safety::SafetyLayer& s) {
    ReplayOptions o;
    o.to = spec(bus);
    o.robot = &cfg;
    o.safety = &s;
    return o;
  }
};

TEST_F(ReplaySafety, SpeedFourCommandsStayWithinTheLimitsOnTheBus) {
  const auto log = make_log(cfg, std::vector<double>(60, 20.0), step_target);  // 50 Hz
  MotorRig rig(cfg, spec("speed4"));
  anim::safety::SafetyLayer safety;
  auto o = options("speed4", safety);
  o.speed = 4.0;
  const double rate = replay_cycle_rate_hz(log, cfg, o);
  EXPECT_NEAR(rate, 200.0, 0.5);
  configure(safety, rate);
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  ASSERT_EQ(rig.rx_gaps(), 0u);
  EXPECT_EQ(rep->cycles, 60u);
  EXPECT_NEAR(rep->cycle_rate_hz, 200.0, 0.5);
  const auto a = motion_commands(rig, cfg.joints[0]);
  const Motion m = measure(a, 10);
  std::printf("speed 4: %zu commands %.2f ms apart, v %.3f a %.2f j %.0f, v(10 cycles) %.3f\n", m.n,
              m.dt * 1e3, m.v, m.a, m.j, m.v_window);
  EXPECT_NEAR(m.dt, 0.005, 0.0005);  // the limiter's step is the spacing on the bus
  expect_within_limits(m, cfg.joints[0], 10);
  EXPECT_GT(a.back().c.p, 0.3f);  // and it did move
}

TEST_F(ReplaySafety, SpeedFourWithTheLimiterAtTheLogRateIsRefused) {
  // What `motion replay --speed 4` used to configure: one limiter step per recorded 20 ms while
  // cycles go out 5 ms apart, i.e. 4x velocity, 16x acceleration and 64x jerk on the motors.
  const auto log = make_log(cfg, std::vector<double>(60, 20.0), step_target);
  MotorRig rig(cfg, spec("speed4log"));
  anim::safety::SafetyLayer safety;
  configure(safety, command_rate_hz(log, cfg));
  auto o = options("speed4log", safety);
  o.speed = 4.0;
  auto rep = replay_log(log, o);
  rig.stop();
  const auto a = motion_commands(rig, cfg.joints[0]);
  if (a.size() > 20) {
    const Motion m = measure(a, 10);
    std::printf("speed 4, limiter at 50 Hz: %.2f ms apart, v %.3f a %.2f j %.0f\n", m.dt * 1e3, m.v,
                m.a, m.j);
    expect_within_limits(m, cfg.joints[0], 10);
  }
  ASSERT_FALSE(rep) << "replayed with the limiter at 50 Hz and cycles at 200 Hz";
  EXPECT_NE(rep.message().find("50 Hz"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("rate_hz = 200"), std::string::npos) << rep.message();
  EXPECT_TRUE(a.empty());  // refused before anything was sent
}

TEST_F(ReplaySafety, IgnoreTimestampsSendsOneCyclePerGap) {
  const auto log = make_log(cfg, std::vector<double>(60, 20.0), step_target);
  MotorRig rig(cfg, spec("t5"));
  anim::safety::SafetyLayer safety;
  auto o = options("t5", safety);
  o.ignore_timestamps = true;
  o.gap_ms = 5.0;
  EXPECT_NEAR(replay_cycle_rate_hz(log, cfg, o), 200.0, 1e-9);
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  ASSERT_EQ(rig.rx_gaps(), 0u);
  const auto a = motion_commands(rig, cfg.joints[0]);
  const Motion m = measure(a, 10);
  std::printf("-t -g 5: %zu commands %.2f ms apart, v %.3f a %.2f j %.0f, v(10 cycles) %.3f\n", m.n,
              m.dt * 1e3, m.v, m.a, m.j, m.v_window);
  EXPECT_NEAR(m.dt, 0.005, 0.0005);
  expect_within_limits(m, cfg.joints[0], 10);
}

TEST_F(ReplaySafety, IgnoreTimestampsWithTheLimiterAtTheLogRateIsRefused) {
  const auto log = make_log(cfg, std::vector<double>(60, 20.0), step_target);
  MotorRig rig(cfg, spec("t2"));
  anim::safety::SafetyLayer safety;
  configure(safety, command_rate_hz(log, cfg));  // 50 Hz, as `motion replay -t` used to
  auto o = options("t2", safety);
  o.ignore_timestamps = true;
  o.gap_ms = 2.0;
  auto rep = replay_log(log, o);
  rig.stop();
  const auto a = motion_commands(rig, cfg.joints[0]);
  if (a.size() > 20) expect_within_limits(measure(a, 10), cfg.joints[0], 10);
  ASSERT_FALSE(rep);
  EXPECT_NE(rep.message().find("-g 2 ms"), std::string::npos) << rep.message();
  // A zero gap cannot be a limiter step at all.
  o.gap_ms = 0.0;
  auto rep0 = replay_log(log, o);
  ASSERT_FALSE(rep0);
  EXPECT_NE(rep0.message().find("gap > 0"), std::string::npos) << rep0.message();
}

TEST_F(ReplaySafety, UnevenGapsInTheLogDoNotSpeedUpTheMotors) {
  // 50 Hz recording (the median gap) whose cycles 12..41, during the move, came 5 ms apart:
  // replayed at log time they would go out 4x faster than the limiter's 20 ms step.
  std::vector<double> gaps(100, 20.0);
  for (std::size_t k = 12; k < 42; ++k) gaps[k] = 5.0;
  const auto log = make_log(cfg, gaps, step_target);
  MotorRig rig(cfg, spec("uneven"));
  anim::safety::SafetyLayer safety;
  auto o = options("uneven", safety);
  EXPECT_NEAR(replay_cycle_rate_hz(log, cfg, o), 50.0, 0.5);
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  ASSERT_EQ(rig.rx_gaps(), 0u);
  const auto a = motion_commands(rig, cfg.joints[0]);
  const Motion m = measure(a, 5);
  std::printf("uneven log: %zu commands %.2f ms apart, v %.3f a %.2f j %.0f, v(5 cycles) %.3f\n",
              m.n, m.dt * 1e3, m.v, m.a, m.j, m.v_window);
  EXPECT_NEAR(m.dt, 0.020, 0.002);
  expect_within_limits(m, cfg.joints[0], 5);
}

TEST_F(ReplaySafety, LoopsFollowEachOtherOnTheCycleGrid) {
  // The second loop's first cycle (back to 0 from 1.2 rad) comes one step after the first
  // loop's last: a pause there would be a limiter step longer than the real one.
  const auto log = make_log(cfg, std::vector<double>(40, 20.0), step_target);
  MotorRig rig(cfg, spec("loops"));
  anim::safety::SafetyLayer safety;
  auto o = options("loops", safety);
  o.loops = 2;
  o.gap_ms = 300.0;  // ignored through safety
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  ASSERT_EQ(rig.rx_gaps(), 0u);
  EXPECT_EQ(rep->cycles, 80u);
  const auto a = motion_commands(rig, cfg.joints[0]);
  const Motion m = measure(a, 5);
  EXPECT_NEAR(m.dt, 0.020, 0.002);
  expect_within_limits(m, cfg.joints[0], 5);
  double max_gap = 0;
  for (std::size_t k = 1; k < a.size(); ++k)
    max_gap = std::max(max_gap, static_cast<double>(a[k].t - a[k - 1].t) * 1e-9);
  EXPECT_LT(max_gap, 0.2) << "paused between loops";
}

TEST_F(ReplaySafety, StartsFromTheMeasuredMotorPositions) {
  // The recording starts at a = b = 0, the robot stands at a = 0.8, b = -0.3.
  const auto log = make_log(cfg, std::vector<double>(40, 20.0), [](int) { return 0.f; });
  MotorRig rig(cfg, spec("start"), {{"a", 0.8}, {"b", -0.3}});
  anim::safety::SafetyLayer safety;
  auto o = options("start", safety);
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  EXPECT_EQ(rep->joints_from_feedback, 2u);
  for (std::size_t j = 0; j < 2; ++j) {
    const auto c = motion_commands(rig, cfg.joints[j]);
    ASSERT_GT(c.size(), 20u);
    const double q = quantum(cfg.joints[j].ranges.p_min, cfg.joints[j].ranges.p_max, 16);
    const double start = j == 0 ? 0.8 : -0.3;
    // The first command the motor executes holds it where it is (no step to the file's 0) ...
    EXPECT_NEAR(c.front().c.p, start, 2 * q) << cfg.joints[j].name;
    // ... and from there it moves towards the recording within the limits.
    EXPECT_LE(std::abs(c[1].c.p - c[0].c.p), kVmax * 0.02 + 2 * q);
    EXPECT_LT(std::abs(c.back().c.p), std::abs(start)) << cfg.joints[j].name;
    expect_within_limits(measure(c, 5), cfg.joints[j], 5);
  }
}

TEST_F(ReplaySafety, RefusesToStartWithoutFeedback) {
  const auto log = make_log(cfg, std::vector<double>(20, 20.0), step_target);
  auto listener = open_bus(spec("silent"));  // a bus member that never answers
  ASSERT_TRUE(listener);
  anim::safety::SafetyLayer safety;
  auto o = options("silent", safety);
  o.feedback_timeout_ms = 200;
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  auto rep = replay_log(log, o);
  ASSERT_FALSE(rep);
  EXPECT_NE(rep.message().find("no feedback"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("'a'"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("'b'"), std::string::npos) << rep.message();
  EXPECT_EQ(safety.state(), anim::safety::SafetyState::kDisabled);
  // Only the probes went out (enter-motor-mode), no command.
  CanFrame f;
  int probes = 0;
  while ((*listener)->receive(f, nullptr)) {
    EXPECT_EQ(as_special(f), MitSpecial::kEnter);
    ++probes;
  }
  EXPECT_GE(probes, 2);
}

TEST_F(ReplaySafety, FeedForwardTorqueNeedsAnEffortLimit) {
  // 5 Nm recorded on both joints; b has an effort limit of 2 Nm, a none.
  const auto log = make_log(cfg, std::vector<double>(30, 20.0), step_target, 5.f);
  MotorRig rig(cfg, spec("tff"));
  anim::safety::SafetyLayer safety;
  auto o = options("tff", safety);
  configure(safety, replay_cycle_rate_hz(log, cfg, o),
            "[safety.joint_limits.b]\nmax_effort = 2.0\n");
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  const double qt = quantum(-10.f, 10.f, 12);
  const auto a = motion_commands(rig, cfg.joints[0]);
  const auto b = motion_commands(rig, cfg.joints[1]);
  ASSERT_GT(a.size(), 10u);
  ASSERT_GT(b.size(), 10u);
  for (const auto& c : a) EXPECT_NEAR(c.c.t_ff, 0.0, qt) << "no effort limit: dropped";
  for (const auto& c : b) EXPECT_NEAR(c.c.t_ff, 2.0, qt) << "clamped to the effort limit";
}

TEST_F(ReplaySafety, RefusesWhenTheEStopGpioCannotBeOpened) {
  const auto log = make_log(cfg, std::vector<double>(20, 20.0), step_target);
  MotorRig rig(cfg, spec("gpio"));
  anim::safety::SafetyLayer safety;
  auto o = options("gpio", safety);
  configure(safety, replay_cycle_rate_hz(log, cfg, o),
            "[safety.gpio]\nenabled = true\nchip = \"anim-test-no-such-chip\"\nestop_line = 17\n"
            "enable_line = 27\n");
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_FALSE(rep) << "replayed without the configured e-stop";
  EXPECT_NE(rep.message().find("e-stop GPIO"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("anim-test-no-such-chip"), std::string::npos) << rep.message();
  EXPECT_TRUE(rig.received().empty()) << "nothing may reach the motors";
}

TEST_F(ReplaySafety, PressedEStopKeepsTheMotorsDamped) {
  const auto log = make_log(cfg, std::vector<double>(30, 20.0), step_target);
  MotorRig rig(cfg, spec("estop"));
  anim::safety::SafetyLayer safety;
  auto o = options("estop", safety);
  // [safety.gpio] enabled: the fakes stand in for the GPIO (there is none on this machine).
  configure(safety, replay_cycle_rate_hz(log, cfg, o),
            "[safety.gpio]\nenabled = true\nestop_line = 17\nenable_line = 27\n");
  anim::safety::FakeEStopInput estop(true);
  anim::safety::FakeEnableOutput enable;
  o.estop = &estop;
  o.enable = &enable;
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  EXPECT_EQ(rep->safety_state, "faulted");
  EXPECT_EQ(rep->damping_frames, 60u);
  EXPECT_TRUE(motion_commands(rig, cfg.joints[0]).empty());
  EXPECT_TRUE(motion_commands(rig, cfg.joints[1]).empty());
  EXPECT_GE(estop.reads(), 30);  // read on every cycle
  EXPECT_FALSE(enable.level());
  for (bool w : enable.writes()) EXPECT_FALSE(w);
}

TEST_F(ReplaySafety, ReleasedEStopLetsTheReplayRun) {
  const auto log = make_log(cfg, std::vector<double>(30, 20.0), step_target);
  MotorRig rig(cfg, spec("estop_ok"));
  anim::safety::SafetyLayer safety;
  auto o = options("estop_ok", safety);
  configure(safety, replay_cycle_rate_hz(log, cfg, o));
  anim::safety::FakeEStopInput estop(false);
  anim::safety::FakeEnableOutput enable;
  o.estop = &estop;
  o.enable = &enable;
  auto rep = replay_log(log, o);
  rig.stop();
  ASSERT_TRUE(rep) << rep.message();
  EXPECT_EQ(rep->safety_state, "running");
  EXPECT_TRUE(enable.level());
  EXPECT_GT(motion_commands(rig, cfg.joints[0]).size(), 20u);
}

}  // namespace
