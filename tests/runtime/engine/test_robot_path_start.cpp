// RobotPath start-up against a simulated CAN bus: the layer starts from motor feedback only,
// waits for it, and keeps the motors disabled when a mapped joint never replies; and the safety
// config's joint order must name the robot's joints in the robot's order.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "runtime/engine/robot_path.hpp"
#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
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

  Rig() {
    auto c = can::load_robot_can_config(kCanConfig);
    EXPECT_TRUE(c) << c.message();
    cfg = *c;
    // The motor side joins the bus first so it sees the sink's enable frames.
    auto b = can::open_bus("sim:" + bus_name);
    EXPECT_TRUE(b) << b.message();
    motor_bus = std::move(*b);
    motors = std::make_unique<can::SimMotorGroup>(cfg, 0);
    for (size_t i = 0; i < motors->motors().size(); ++i)
      motors->motors()[i].set_position(0.2 + 0.01 * static_cast<double>(i));
    engine::RobotPathParams rp;
    rp.retarget = kSrc + "/config/robots/default_humanoid.toml";
    rp.safety = kSrc + "/config/safety/default.toml";
    rp.estop = "fake";
    rp.can = true;
    rp.can_robot = kCanConfig;
    rp.can_bus = "sim:" + bus_name;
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
