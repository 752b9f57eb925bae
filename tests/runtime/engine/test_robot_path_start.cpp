// RobotPath start-up against a simulated CAN bus: the layer starts from motor feedback only,
// waits for it, and keeps the motors disabled when a mapped joint never replies; while running,
// a motor that stops answering, a lost CAN link or a motor that reports a fault (over-current,
// ...) faults the layer; and the safety config's joint order must name the robot's joints in the
// robot's order.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "runtime/engine/robot_path.hpp"
#include "runtime/safety/joint_limits.hpp"
#include "runtime/safety/safety_params.hpp"
#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/can_sink.hpp"
#include "transports/can/sim_bus.hpp"
#include "transports/can/sim_motor.hpp"

using namespace anim;
namespace can = anim::transports::can;
using namespace std::chrono_literals;

namespace {

const std::string kSrc = ANIM_SOURCE_DIR;
const std::string kCanConfig = kSrc + "/config/robots/default_humanoid_can.toml";
constexpr int64_t kFrameNs = 20'000'000;  // 50 Hz

stream::SkeletonInfo skeleton() {
  stream::SkeletonInfo sk;
  sk.joint_names = {
      "Hips",       "Spine",  "Chest",      "Neck",       "Head",       "Shoulder_L", "UpperArm_L",
      "LowerArm_L", "Hand_L", "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",     "UpperLeg_L",
      "LowerLeg_L", "Foot_L", "Toes_L",     "UpperLeg_R", "LowerLeg_R", "Foot_R",     "Toes_R"};
  sk.parents = {-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19};
  return sk;
}

// The e-stop stays the default (none): the tests that run the layer choose one themselves.
engine::RobotPathParams can_params(const std::string& bus,
                                   const std::string& can_config = kCanConfig) {
  engine::RobotPathParams rp;
  rp.retarget = kSrc + "/config/robots/default_humanoid.toml";
  rp.safety = kSrc + "/config/safety/default.toml";
  rp.can = true;
  rp.can_robot = can_config;
  rp.can_bus = bus;
  return rp;
}

// A standing pose (metres, +y up, facing +z, left = +x) in skeleton() order.
std::vector<float> standing_pose() {
  return {0.00f,  1.00f, 0.00f, 0.00f,  1.10f, 0.00f, 0.00f,  1.30f, 0.00f,  // hips..chest
          0.00f,  1.50f, 0.00f, 0.00f,  1.65f, 0.02f,                        // neck, head
          0.08f,  1.45f, 0.00f, 0.18f,  1.45f, 0.00f, 0.20f,  1.18f, 0.02f,  // left arm
          0.21f,  0.95f, 0.05f,                                              // left hand
          -0.08f, 1.45f, 0.00f, -0.18f, 1.45f, 0.00f, -0.20f, 1.18f, 0.02f,  // right arm
          -0.21f, 0.95f, 0.05f,                                              // right hand
          0.10f,  0.95f, 0.00f, 0.10f,  0.52f, 0.02f, 0.10f,  0.08f, 0.00f,  // left leg
          0.10f,  0.02f, 0.13f,                                              // left toes
          -0.10f, 0.95f, 0.00f, -0.10f, 0.52f, 0.02f, -0.10f, 0.08f, 0.00f,  // right leg
          -0.10f, 0.02f, 0.13f};
}

std::string status_string(const engine::RobotPath& r, const char* key) {
  const mpk::Value st = r.status_value();
  const mpk::Value* v = st.find(key);
  return v && v->as_string() ? *v->as_string() : std::string("<missing>");
}

// The daemon's robot path with the CAN sink on a private simulated bus, and simulated motors on
// the other end of that bus that the test pumps by hand (or not, to lose their feedback).
struct Rig {
  std::string bus_name = "rpstart-" + std::to_string(getpid()) + "-" +
                         std::to_string(reinterpret_cast<uintptr_t>(this) & 0xffff);
  can::RobotCanConfig cfg;
  std::unique_ptr<can::CanBus> motor_bus;
  std::unique_ptr<can::SimMotorGroup> motors;
  std::unique_ptr<engine::RobotPath> path;
  std::vector<std::unique_ptr<transports::Sink>> sinks;
  std::vector<float> pose = standing_pose();
  int64_t t = 1'000'000'000;
  std::vector<uint32_t> silent;  // CAN ids whose motors do not answer

  explicit Rig(const std::string& can_config = kCanConfig) {
    auto c = can::load_robot_can_config(can_config);
    EXPECT_TRUE(c) << c.message();
    cfg = *c;
    // The motor side joins the bus first so it sees the sink's enable frames.
    auto b = can::open_bus("sim:" + bus_name);
    EXPECT_TRUE(b) << b.message();
    motor_bus = std::move(*b);
    motors = std::make_unique<can::SimMotorGroup>(cfg, 0);
    for (size_t i = 0; i < motors->motors().size(); ++i)
      motors->motors()[i].set_position(0.2 + 0.01 * static_cast<double>(i));
    engine::RobotPathParams rp = can_params("sim:" + bus_name, can_config);
    rp.estop = "fake";
    auto r = engine::RobotPath::create(rp, skeleton(), 50.0);
    EXPECT_TRUE(r) << r.message();
    path = std::move(*r);
    sinks = path->take_sinks();
    for (auto& s : sinks) EXPECT_TRUE(s->open()) << s->name();
  }

  void pump_motors() {
    can::CanFrame f, reply;
    std::vector<can::CanFrame> replies;
    while (motor_bus->receive(f, nullptr)) {
      bool mute = false;
      for (uint32_t id : silent) mute = mute || f.arbitration_id() == id;
      if (!mute && motors->handle(f, &reply)) replies.push_back(reply);
    }
    if (!replies.empty()) motor_bus->send(replies);
  }

  // One daemon frame in Runtime order: sinks poll (on_tick), then the path, then the sinks.
  transports::OutputFrame frame(bool motors_answer) {
    if (motors_answer) {
      std::this_thread::sleep_for(1ms);  // loopback UDP: let the frames of the last tick arrive
      pump_motors();
      std::this_thread::sleep_for(1ms);
    }
    for (auto& s : sinks) s->poll();
    transports::OutputFrame o;
    o.human_joints = pose;
    o.t_mono_ns = t;
    t += kFrameNs;
    path->process(o);
    for (auto& s : sinks) s->send(o);
    return o;
  }

  can::CanSink* can_sink() {
    for (auto& s : sinks)
      if (auto* c = dynamic_cast<can::CanSink*>(s.get())) return c;
    ADD_FAILURE() << "no CAN sink";
    return nullptr;
  }

  // Runs frames with answering motors until the layer is running (or gives up).
  bool run_until_running() {
    for (int k = 0; k < 200; ++k) {
      frame(true);
      if (status_string(*path, "safety_state") == "running") return true;
    }
    return false;
  }

  // The simulated motor of URDF joint `name`.
  can::SimMotor& motor(const std::string& name) {
    const int ci = cfg.joint_index(name);
    EXPECT_GE(ci, 0) << name;
    return motors->motors()[static_cast<size_t>(std::max(ci, 0))];
  }

  // Joint position the motor of URDF joint `name` reports (motor frame -> joint frame).
  float motor_joint_position(const std::string& name) {
    const int ci = cfg.joint_index(name);
    EXPECT_GE(ci, 0) << name;
    const auto& m = motors->motors()[static_cast<size_t>(ci)];
    float q = 0, dq = 0, tau = 0;
    motor_to_joint(cfg.joints[static_cast<size_t>(ci)], m.position(), 0.f, 0.f, &q, &dq, &tau);
    return q;
  }
};

// Used to start at the retargeted first pose for joints whose motors had not replied, so
// enabling commanded a jump from wherever the motors really were.
TEST(RobotPathStart, WaitsForEveryMotorThenStartsWhereTheMotorsAre) {
  Rig rig;
  // Motors silent (feedback lost): good frames flow, motors must stay disabled.
  for (int k = 0; k < 30; ++k) {
    const auto o = rig.frame(false);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
    ASSERT_TRUE(o.has_flag(transports::kFlagEstop));
  }
  EXPECT_EQ(status_string(*rig.path, "motor_feedback"), "waiting");
  EXPECT_EQ(status_string(*rig.path, "enable_blocked"), "");  // still within the wait
  EXPECT_NE(rig.path->summary().find("waiting for motor feedback"), std::string::npos)
      << rig.path->summary();

  // Motors answer: the start is their position, then the layer enables.
  bool started = false, enabled = false;
  for (int k = 0; k < 100 && !enabled; ++k) {
    const auto o = rig.frame(true);
    enabled = rig.path->motors_enabled();
    if (!started && status_string(*rig.path, "motor_feedback") == "complete") {
      started = true;
      // The start frame holds the start positions: every joint where its motor is.
      ASSERT_EQ(o.robot_joint_names.size(), o.robot_position.size());
      for (size_t j = 0; j < o.robot_joint_names.size(); ++j) {
        const std::string& name = o.robot_joint_names[j];
        if (rig.cfg.joint_index(name) < 0) continue;
        EXPECT_NEAR(o.robot_position[j], rig.motor_joint_position(name), 1e-3) << name;
      }
    }
  }
  EXPECT_TRUE(started);
  EXPECT_TRUE(enabled) << rig.path->summary();
  EXPECT_EQ(status_string(*rig.path, "enable_blocked"), "");
}

// A mapped joint that never replies (dead motor, wrong reply id) blocks enabling for the run,
// and the status names it.
TEST(RobotPathStart, AJointWithoutFeedbackKeepsTheMotorsDisabled) {
  Rig rig;
  const std::string silent_joint = "left_knee_joint";
  const int ci = rig.cfg.joint_index(silent_joint);
  ASSERT_GE(ci, 0);
  rig.silent.push_back(rig.cfg.joints[static_cast<size_t>(ci)].can_id);
  for (int k = 0; k < 200; ++k) {  // 4 s of frames, past the bounded wait
    const auto o = rig.frame(true);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
    ASSERT_TRUE(o.has_flag(transports::kFlagEstop));
  }
  const std::string why = status_string(*rig.path, "enable_blocked");
  EXPECT_NE(why.find("no CAN motor feedback"), std::string::npos) << why;
  EXPECT_NE(why.find(silent_joint), std::string::npos) << why;
  EXPECT_EQ(status_string(*rig.path, "motor_feedback"), "timed_out");
  EXPECT_NE(rig.path->summary().find("MOTORS BLOCKED"), std::string::npos) << rig.path->summary();
  const mpk::Value st = rig.path->status_value();
  const mpk::Value* fresh = st.find("fresh_frames");
  ASSERT_NE(fresh, nullptr);
  EXPECT_GT(fresh->as_double(), 100.0) << "the test pose must retarget, or nothing was tested";

  // Late feedback does not un-block: an operator has to look at why it was missing.
  rig.silent.clear();
  for (int k = 0; k < 50; ++k) {
    rig.frame(true);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
  }
}

// Feedback age was only checked at start-up: a motor that stopped answering (or a whole bus
// after its adapter vanished) left the daemon reporting "running, motors on" indefinitely.
TEST(RobotPathCanWatchdog, AMotorThatStopsAnsweringFaultsWithinTheTimeoutAndIsNamed) {
  Rig rig;
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  for (int k = 0; k < 25; ++k) rig.frame(true);  // half a second of normal running
  ASSERT_EQ(status_string(*rig.path, "safety_state"), "running");
  ASSERT_EQ(status_string(*rig.path, "can_fault"), "");

  const std::string silent_joint = "left_knee_joint";
  const int ci = rig.cfg.joint_index(silent_joint);
  ASSERT_GE(ci, 0);
  rig.silent.push_back(rig.cfg.joints[static_cast<size_t>(ci)].can_id);
  // 200 ms default at 20 ms a frame: the last reply was read the frame before the silence, so
  // the age passes the timeout at frame 10 (220 ms); up to two more frames for a reply that
  // was late on the loopback socket.
  int faulted_at = -1;
  for (int k = 0; k < 40 && faulted_at < 0; ++k) {
    rig.frame(true);
    if (status_string(*rig.path, "safety_state") != "running") faulted_at = k;
  }
  ASSERT_GE(faulted_at, 0) << "never faulted: " << rig.path->summary();
  EXPECT_GE(faulted_at, 9) << "faulted before the timeout";
  EXPECT_LE(faulted_at, 12) << "faulted late";
  EXPECT_EQ(status_string(*rig.path, "fault_reason"), "external");
  const std::string why = status_string(*rig.path, "can_fault");
  EXPECT_NE(why.find("no CAN motor feedback from " + silent_joint + " for "), std::string::npos)
      << why;
  EXPECT_EQ(why.find("more joint"), std::string::npos) << "only one joint was silent: " << why;
  EXPECT_NE(status_string(*rig.path, "enable_blocked").find(silent_joint), std::string::npos);

  // Controlled stop, then the motors stay off for the run: damping (e-stop flag) on the wire.
  for (int k = 0; k < 200 && rig.path->motors_enabled(); ++k) rig.frame(true);
  ASSERT_FALSE(rig.path->motors_enabled()) << rig.path->summary();
  rig.silent.clear();
  for (int k = 0; k < 50; ++k) {
    const auto o = rig.frame(true);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
    ASSERT_TRUE(o.has_flag(transports::kFlagEstop));
  }
  EXPECT_NE(rig.path->summary().find("MOTORS BLOCKED: no CAN motor feedback from " + silent_joint),
            std::string::npos)
      << rig.path->summary();
}

TEST(RobotPathCanWatchdog, AHealthyRunNeverTripsIt) {
  Rig rig;
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  for (int k = 0; k < 300; ++k) {  // 6 s of frame time
    rig.frame(true);
    ASSERT_TRUE(rig.path->motors_enabled()) << "frame " << k << ": " << rig.path->summary();
  }
  EXPECT_EQ(status_string(*rig.path, "safety_state"), "running");
  EXPECT_EQ(status_string(*rig.path, "can_fault"), "");
  EXPECT_EQ(status_string(*rig.path, "can_link"), "ok");
  EXPECT_EQ(status_string(*rig.path, "can_record"), "off");
  const mpk::Value st = rig.path->status_value();
  const mpk::Value* timeout = st.find("feedback_timeout_ms");
  ASSERT_NE(timeout, nullptr);
  EXPECT_EQ(timeout->as_double(), 200.0);
}

// The adapter vanishing (ENODEV on every write) faults at once, without waiting for the
// feedback timeout.
TEST(RobotPathCanWatchdog, ALostCanLinkFaultsAtOnce) {
  Rig rig;
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  can::CanSink* sink = rig.can_sink();
  ASSERT_NE(sink, nullptr);
  auto* bus = dynamic_cast<can::SimBus*>(sink->bus(0));
  ASSERT_NE(bus, nullptr);
  bus->inject_link_error(ENODEV);
  rig.frame(true);  // its send meets the missing interface
  rig.frame(true);  // the next frame's check faults the layer
  EXPECT_NE(status_string(*rig.path, "safety_state"), "running") << rig.path->summary();
  const std::string why = status_string(*rig.path, "can_fault");
  EXPECT_NE(why.find("CAN link lost"), std::string::npos) << why;
  EXPECT_NE(why.find("ENODEV"), std::string::npos) << why;
  EXPECT_NE(status_string(*rig.path, "can_link").find("link lost"), std::string::npos);
  EXPECT_FALSE(sink->stats().healthy);
}

// The default humanoid's CAN map for Damiao motors, in a temporary file removed with this
// object: replies on id + 0x100 (Damiao's default id + 0x10 would land on other joints' command
// ids).
struct DamiaoCanConfig {
  std::string path = (std::filesystem::temp_directory_path() /
                      ("anim_rp_damiao_" + std::to_string(getpid()) + ".toml"))
                         .string();
  DamiaoCanConfig() {
    std::ifstream in(kCanConfig);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = std::regex_replace(ss.str(), std::regex("protocol = \"cubemars\""),
                                                "protocol = \"damiao\"");
    std::ostringstream out;
    std::istringstream lines(text);
    const std::regex id_line("^id = 0x([0-9A-Fa-f]+)$");
    for (std::string line; std::getline(lines, line);) {
      out << line << "\n";
      std::smatch m;
      if (std::regex_match(line, m, id_line))
        out << "reply_id = 0x" << std::hex << (0x100 + std::stoi(m[1].str(), nullptr, 16))
            << std::dec << "\n";
    }
    std::ofstream(path) << out.str();
  }
  ~DamiaoCanConfig() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
  DamiaoCanConfig(const DamiaoCanConfig&) = delete;
  DamiaoCanConfig& operator=(const DamiaoCanConfig&) = delete;
};

// Limits the layer enforces on the output frames, in URDF joint order, as the path loads them.
std::vector<safety::JointLimits> enforced_limits(const std::vector<std::string>& names) {
  auto urdf = safety::limits_from_urdf_file(kSrc + "/config/robots/default_humanoid.urdf", names);
  EXPECT_TRUE(urdf) << urdf.message();
  if (!urdf) return {};
  auto sp = safety::load_safety_config(kSrc + "/config/safety/default.toml", *urdf);
  EXPECT_TRUE(sp) << sp.message();
  return sp ? sp->joints : std::vector<safety::JointLimits>{};
}

// Every output frame from the first of `frames` on stays within position, velocity,
// acceleration and jerk limits (differences of the frames' velocities at 50 Hz).
void expect_within_limits(const std::vector<transports::OutputFrame>& frames,
                          const std::vector<std::vector<float>>& pos,
                          const std::vector<std::vector<float>>& vel) {
  ASSERT_FALSE(frames.empty());
  const auto& names = frames.front().robot_joint_names;
  const auto lim = enforced_limits(std::vector<std::string>(names.begin(), names.end()));
  ASSERT_EQ(lim.size(), names.size());
  const double dt = static_cast<double>(kFrameNs) * 1e-9;
  for (size_t k = 0; k < pos.size(); ++k)
    for (size_t j = 0; j < lim.size(); ++j) {
      const auto& l = lim[j];
      const double p = pos[k][j], v = vel[k][j];
      if (l.has_position_limits) {
        EXPECT_GE(p, l.min_position - 1e-5) << names[j] << " frame " << k;
        EXPECT_LE(p, l.max_position + 1e-5) << names[j] << " frame " << k;
      }
      EXPECT_LE(std::abs(v), l.max_velocity * (1 + 1e-6) + 1e-4) << names[j] << " frame " << k;
      if (k < 1) continue;
      const double a = (v - vel[k - 1][j]) / dt;
      EXPECT_LE(std::abs(a), l.max_acceleration * (1 + 1e-6) + 1e-2) << names[j] << " frame " << k;
      if (k < 2) continue;
      const double a_prev = (static_cast<double>(vel[k - 1][j]) - vel[k - 2][j]) / dt;
      EXPECT_LE(std::abs(a - a_prev) / dt, l.max_jerk * (1 + 1e-6) + 1.0)
          << names[j] << " frame " << k;
    }
}

// A fault code from a motor was decoded, stored in the feedback and ignored: the robot kept
// running on a motor reporting over-current. Now one such reply stops the run: `running` ->
// `stopping` (braking within the limits) -> `faulted`, and the status names the joint and the
// code. The arm is moving when the fault arrives, so the stop has something to brake.
void expect_motor_fault_stops_the_run(Rig& rig, uint8_t code, const std::string& meaning) {
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  for (int k = 0; k < 25; ++k) rig.frame(true);  // settled at the standing pose
  ASSERT_EQ(status_string(*rig.path, "safety_state"), "running");
  // Raise the left forearm to the front: the left shoulder and elbow move.
  rig.pose[7 * 3 + 0] = 0.20f, rig.pose[7 * 3 + 1] = 1.45f, rig.pose[7 * 3 + 2] = 0.26f;
  rig.pose[8 * 3 + 0] = 0.21f, rig.pose[8 * 3 + 1] = 1.46f, rig.pose[8 * 3 + 2] = 0.45f;
  std::vector<transports::OutputFrame> frames;
  std::vector<std::vector<float>> pos, vel;
  auto keep = [&](const transports::OutputFrame& o) {
    frames.push_back(o);
    pos.emplace_back(o.robot_position.begin(), o.robot_position.end());
    vel.emplace_back(o.robot_velocity.begin(), o.robot_velocity.end());
  };
  for (int k = 0; k < 4; ++k) keep(rig.frame(true));
  float speed = 0.f;
  for (float v : vel.back()) speed = std::max(speed, std::abs(v));
  ASSERT_GT(speed, 0.5f) << "the arm must be moving when the fault arrives";
  ASSERT_EQ(status_string(*rig.path, "safety_state"), "running");
  ASSERT_EQ(status_string(*rig.path, "can_fault"), "");

  const std::string joint = "left_knee_joint";
  rig.motor(joint).inject_error(code);
  int faulted_at = -1;
  bool stopped_in_between = false;
  for (int k = 0; k < 100; ++k) {
    keep(rig.frame(true));
    const std::string st = status_string(*rig.path, "safety_state");
    if (faulted_at < 0 && st != "running") faulted_at = k;
    stopped_in_between = stopped_in_between || st == "stopping";
    if (st == "faulted") break;
  }
  // The reply to the frame that was on the wire when the fault began is read by the next
  // frame's poll; one more frame of slack for a reply late on the loopback socket.
  ASSERT_GE(faulted_at, 0) << "never left running: " << rig.path->summary();
  EXPECT_LE(faulted_at, 2) << "faulted late";
  EXPECT_TRUE(stopped_in_between) << "a fault while moving must brake (stopping), not drop";
  EXPECT_EQ(status_string(*rig.path, "safety_state"), "faulted");
  EXPECT_EQ(status_string(*rig.path, "fault_reason"), "external");
  const std::string why = status_string(*rig.path, "can_fault");
  EXPECT_NE(why.find("motor of " + joint + " reports a fault"), std::string::npos) << why;
  EXPECT_NE(why.find(meaning), std::string::npos) << why;
  EXPECT_NE(status_string(*rig.path, "enable_blocked").find(meaning), std::string::npos);
  EXPECT_NE(rig.path->summary().find("MOTORS BLOCKED: motor of " + joint), std::string::npos)
      << rig.path->summary();
  for (float v : vel.back()) EXPECT_EQ(v, 0.f) << "ended at rest";

  // Motors off for the run, even once the motor reports healthy again.
  rig.motor(joint).inject_error(std::nullopt);
  for (int k = 0; k < 50; ++k) {
    const auto o = rig.frame(true);
    keep(o);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
    ASSERT_TRUE(o.has_flag(transports::kFlagEstop));
  }
  expect_within_limits(frames, pos, vel);
}

TEST(RobotPathCanWatchdog, ACubeMarsMotorReportingOverCurrentStopsTheRun) {
  Rig rig;
  expect_motor_fault_stops_the_run(rig, 2, "CubeMars error code 2 (over-current)");
}

TEST(RobotPathCanWatchdog, ADamiaoMotorReportingOverCurrentStopsTheRun) {
  const DamiaoCanConfig damiao;
  Rig rig(damiao.path);
  ASSERT_EQ(rig.cfg.protocol, can::MitVariant::kDamiao);
  expect_motor_fault_stops_the_run(rig, 0xA, "Damiao status 0xA (over-current)");
}

// Damiao's status nibble is mostly the enable state: 1 (enabled) in every reply of a healthy
// run, 0 before enabling; neither is a fault.
TEST(RobotPathCanWatchdog, ADamiaoRunWithStatusEnabledKeepsRunning) {
  const DamiaoCanConfig damiao;
  Rig rig(damiao.path);
  ASSERT_EQ(rig.cfg.protocol, can::MitVariant::kDamiao);
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  for (int k = 0; k < 150; ++k) {  // 3 s of frame time
    rig.frame(true);
    ASSERT_TRUE(rig.path->motors_enabled()) << "frame " << k << ": " << rig.path->summary();
  }
  EXPECT_EQ(status_string(*rig.path, "safety_state"), "running");
  EXPECT_EQ(status_string(*rig.path, "can_fault"), "");
  can::CanSink* sink = rig.can_sink();
  ASSERT_NE(sink, nullptr);
  for (size_t j = 0; j < rig.cfg.joints.size(); ++j) {
    EXPECT_EQ(sink->feedback(j).error.load(), 1) << rig.cfg.joints[j].name << ": status enabled";
    EXPECT_EQ(sink->feedback(j).fault_replies.load(), 0u) << rig.cfg.joints[j].name;
  }
}

// Only replies that arrive while the motors are on count: a fault a motor reported and cleared
// while the layer was still waiting (here for a silent joint) does not trip the run later.
TEST(RobotPathCanWatchdog, AFaultClearedBeforeEnablingDoesNotTripTheRun) {
  Rig rig;
  const std::string faulty = "left_knee_joint", silent = "right_knee_joint";
  rig.silent.push_back(rig.motor(silent).can_id());
  rig.motor(faulty).inject_error(1);  // over-temperature
  for (int k = 0; k < 20; ++k) {
    rig.frame(true);
    ASSERT_FALSE(rig.path->motors_enabled()) << "frame " << k;
  }
  can::CanSink* sink = rig.can_sink();
  ASSERT_NE(sink, nullptr);
  const size_t ci = static_cast<size_t>(rig.cfg.joint_index(faulty));
  ASSERT_GT(sink->feedback(ci).fault_replies.load(), 0u) << "the fault must have been seen";
  rig.motor(faulty).inject_error(std::nullopt);
  rig.silent.clear();
  ASSERT_TRUE(rig.run_until_running()) << rig.path->summary();
  for (int k = 0; k < 100; ++k) {
    rig.frame(true);
    ASSERT_TRUE(rig.path->motors_enabled()) << "frame " << k << ": " << rig.path->summary();
  }
  EXPECT_EQ(status_string(*rig.path, "can_fault"), "");
}

// A fault that persists is in the motor's next reply after enabling: the layer faults from
// `enabling` (nothing has moved) and never runs.
TEST(RobotPathCanWatchdog, AMotorStillFaultingAtEnableNeverRuns) {
  Rig rig;
  const std::string faulty = "left_ankle_roll_joint";
  rig.motor(faulty).inject_error(4);  // under-voltage
  for (int k = 0; k < 100; ++k) {
    rig.frame(true);
    ASSERT_NE(status_string(*rig.path, "safety_state"), "running") << "frame " << k;
  }
  EXPECT_EQ(status_string(*rig.path, "safety_state"), "faulted");
  EXPECT_FALSE(rig.path->motors_enabled());
  const std::string why = status_string(*rig.path, "can_fault");
  EXPECT_NE(why.find("motor of " + faulty +
                     " reports a fault: CubeMars error code 4 "
                     "(under-voltage)"),
            std::string::npos)
      << why;
}

// A path built for --check-config has no e-stop, motor feedback or CAN watchdog attached: fed
// frames it must neither enable nor produce targets, and it builds no sink.
TEST(RobotPathCheckOnly, NeverDrives) {
  engine::RobotPathParams rp = can_params("sim:unused-check");
  rp.estop = "fake";
  auto r = engine::RobotPath::create(rp, skeleton(), 50.0, engine::RobotPath::Mode::kCheckOnly);
  ASSERT_TRUE(r) << r.message();
  EXPECT_TRUE((*r)->take_sinks().empty());
  const std::vector<float> pose = standing_pose();
  int64_t t = 1'000'000'000;
  for (int k = 0; k < 100; ++k, t += kFrameNs) {
    transports::OutputFrame o;
    o.human_joints = pose;
    o.t_mono_ns = t;
    (*r)->process(o);
    ASSERT_FALSE((*r)->motors_enabled()) << "frame " << k;
    ASSERT_TRUE(o.robot_position.empty()) << "frame " << k;
  }
}

// An explicit timeout under 3 frames would fault a healthy robot (replies are read once a
// frame); the default (-1) follows the rate instead.
TEST(RobotPathCanWatchdog, ATimeoutShorterThanThreeFramesIsRefused) {
  engine::RobotPathParams rp = can_params("sim:unused");
  EXPECT_TRUE(engine::RobotPath::create(rp, skeleton(), 10.0));  // default: 300 ms at 10 Hz
  rp.can_feedback_timeout_ms = 200;
  auto r = engine::RobotPath::create(rp, skeleton(), 10.0);  // 3 frames = 300 ms > 200 ms
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("[can] feedback_timeout_ms = 200"), std::string::npos) << r.message();
  EXPECT_TRUE(engine::RobotPath::create(rp, skeleton(), 50.0));
}

std::vector<std::string> robot_joint_names() {
  engine::RobotPathParams rp;
  rp.retarget = kSrc + "/config/robots/default_humanoid.toml";
  rp.safety = kSrc + "/config/safety/default.toml";
  auto r = engine::RobotPath::create(rp, skeleton(), 50.0);
  EXPECT_TRUE(r) << r.message();
  std::vector<std::string> names;
  if (!r) return names;
  const mpk::Value meta = (*r)->meta_value();
  const mpk::Value* a = meta.find("joint_names");
  if (const mpk::Array* arr = a ? a->as_array() : nullptr)
    for (const auto& v : *arr)
      if (v.as_string()) names.push_back(*v.as_string());
  return names;
}

Result<std::unique_ptr<engine::RobotPath>> create_with_order(const std::vector<std::string>& order,
                                                             const std::string& file) {
  std::ofstream f(file);
  f << "[safety]\njoint_order = [";
  for (size_t i = 0; i < order.size(); ++i) f << (i ? ", " : "") << '"' << order[i] << '"';
  f << "]\n[safety.default_limits]\nmax_velocity = 10\nmax_acceleration = 40\nmax_jerk = 800\n";
  f.close();
  engine::RobotPathParams rp;
  rp.retarget = kSrc + "/config/robots/default_humanoid.toml";
  rp.safety = file;
  return engine::RobotPath::create(rp, skeleton(), 50.0);
}

// Only the joint count used to be compared, so a reordered safety.joint_order limited each
// target with another joint's limits.
TEST(RobotPathStart, SafetyJointOrderMustMatchTheRobotsOrder) {
  const auto names = robot_joint_names();
  ASSERT_GE(names.size(), 4u);
  const std::string file = (std::filesystem::temp_directory_path() /
                            ("anim_rp_order_" + std::to_string(getpid()) + ".toml"))
                               .string();
  auto same = create_with_order(names, file);
  EXPECT_TRUE(same) << same.message();

  auto swapped = names;
  std::swap(swapped[2], swapped[3]);
  auto r = create_with_order(swapped, file);
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("index 2"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("'" + names[3] + "' in the safety config"), std::string::npos)
      << r.message();
  EXPECT_NE(r.message().find("'" + names[2] + "' in the robot"), std::string::npos) << r.message();
  std::filesystem::remove(file);
}

}  // namespace
