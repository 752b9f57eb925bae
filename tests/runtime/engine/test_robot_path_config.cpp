// [robot]/[safety]/[can]/[vmc] keys of the daemon config, and RobotPath::create errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <limits>

#include "runtime/engine/config.hpp"
#include "runtime/engine/robot_path.hpp"

using namespace anim;

namespace {
const std::string kSrc = ANIM_SOURCE_DIR;

// The shipped humanoid retarget and safety configs, by absolute path so the working directory
// does not matter.
engine::RobotPathParams humanoid_params() {
  engine::RobotPathParams rp;
  rp.retarget = kSrc + "/config/robots/default_humanoid.toml";
  rp.safety = kSrc + "/config/safety/default.toml";
  return rp;
}

// The human joints the humanoid retarget config maps. Flat under Hips: only the avatar ([vmc],
// off here) reads the hierarchy.
stream::SkeletonInfo humanoid_skeleton() {
  stream::SkeletonInfo sk;
  sk.joint_names = {
      "Hips",       "Spine",  "Chest",      "Neck",       "Head",       "Shoulder_L", "UpperArm_L",
      "LowerArm_L", "Hand_L", "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",     "UpperLeg_L",
      "LowerLeg_L", "Foot_L", "Toes_L",     "UpperLeg_R", "LowerLeg_R", "Foot_R",     "Toes_R"};
  sk.parents.assign(sk.joint_names.size(), 0);
  sk.parents[0] = -1;
  return sk;
}
}  // namespace

TEST(RobotPathConfig, DefaultsLeaveTheRobotPathOff) {
  auto p = engine::parse_config("[model]\nfake = true\n", "t.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_FALSE(p->robot.enabled());
  EXPECT_EQ(p->robot.topic_joints, "joints");
  EXPECT_EQ(p->robot.vmc_port, 39539);
}

TEST(RobotPathConfig, ParsesAllSections) {
  auto p = engine::parse_config(
      "[robot]\nretarget = \"r.toml\"\nurdf = \"u.urdf\"\n[safety]\nconfig = \"s.toml\"\n"
      "estop = \"fake\"\n[can]\nenabled = true\nrobot = \"c.toml\"\nbus = \"sim:x\"\n"
      "record = \"/tmp/x.log\"\n[vmc]\nenabled = true\nport = 4000\n",
      "t.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_TRUE(p->robot.enabled());
  EXPECT_EQ(p->robot.retarget, "r.toml");
  EXPECT_EQ(p->robot.urdf, "u.urdf");
  EXPECT_EQ(p->robot.estop, "fake");
  EXPECT_TRUE(p->robot.can);
  EXPECT_EQ(p->robot.can_bus, "sim:x");
  EXPECT_EQ(p->robot.can_record, "/tmp/x.log");
  EXPECT_EQ(p->robot.vmc_port, 4000);
}

TEST(RobotPathConfig, ErrorsNameKeyAndLine) {
  auto bad_estop = engine::parse_config("[safety]\n\nestop = \"maybe\"\n", "t.toml");
  ASSERT_FALSE(bad_estop);
  EXPECT_NE(bad_estop.message().find("t.toml:3"), std::string::npos) << bad_estop.message();
  EXPECT_NE(bad_estop.message().find("estop"), std::string::npos);
  auto bad_port = engine::parse_config("[vmc]\nport = 70000\n", "t.toml");
  ASSERT_FALSE(bad_port);
  EXPECT_NE(bad_port.message().find("t.toml:2"), std::string::npos) << bad_port.message();
  auto typo = engine::parse_config("[can]\nbuss = \"sim:x\"\n", "t.toml");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.message().find("buss"), std::string::npos);
  auto no_robot = engine::parse_config("[can]\nenabled = true\n", "t.toml");
  ASSERT_FALSE(no_robot);
  EXPECT_NE(no_robot.message().find("[can] robot"), std::string::npos) << no_robot.message();
}

TEST(RobotPathConfig, CanWatchdogAndRecordCapKeys) {
  auto d = engine::parse_config("[model]\nfake = true\n", "t.toml");
  ASSERT_TRUE(d) << d.message();
  EXPECT_EQ(d->robot.can_feedback_timeout_ms, -1);  // 200 ms, or 3 frames if longer
  EXPECT_EQ(d->robot.can_record_max_mb, 1024);
  auto p = engine::parse_config("[can]\nfeedback_timeout_ms = 0\nrecord_max_mb = 0\n", "t.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(p->robot.can_feedback_timeout_ms, 0);
  EXPECT_EQ(p->robot.can_record_max_mb, 0);
  for (const char* text :
       {"[can]\n\nfeedback_timeout_ms = -2\n", "[can]\n\nfeedback_timeout_ms = 600000\n",
        "[can]\n\nrecord_max_mb = -5\n", "[can]\n\nrecord_max_mb = 1.5\n"}) {
    auto bad = engine::parse_config(text, "t.toml");
    ASSERT_FALSE(bad) << text;
    EXPECT_NE(bad.message().find("t.toml:3"), std::string::npos) << bad.message();
  }
}

// The watchdog's lower bound depends on the frame rate, so RobotPath checks it, naming the key.
TEST(RobotPathConfig, FeedbackTimeoutIsCheckedAgainstTheFrameRate) {
  engine::RobotPathParams rp = humanoid_params();
  rp.can = true;
  rp.can_robot = kSrc + "/config/robots/default_humanoid_can.toml";
  rp.can_bus = "sim:unused";
  const stream::SkeletonInfo sk = humanoid_skeleton();
  rp.can_feedback_timeout_ms = 50;  // 2.5 frames at 50 Hz
  auto r = engine::RobotPath::create(rp, sk, 50.0);
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("[can] feedback_timeout_ms = 50"), std::string::npos) << r.message();
  rp.can_feedback_timeout_ms = 60;
  EXPECT_TRUE(engine::RobotPath::create(rp, sk, 50.0));
  rp.can_feedback_timeout_ms = 0;  // off: no bound
  EXPECT_TRUE(engine::RobotPath::create(rp, sk, 1.0));
}

TEST(RobotPath, MissingRetargetConfigIsAnErrorNotACrash) {
  engine::RobotPathParams rp;
  rp.retarget = "/nonexistent/robot.toml";
  stream::SkeletonInfo sk;
  sk.joint_names = {"Hips"};
  sk.parents = {-1};
  auto r = engine::RobotPath::create(rp, sk, 50.0);
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("[robot] retarget"), std::string::npos) << r.message();
}

TEST(RobotPath, GpioFailureBlocksMotorsButRuns) {
  engine::RobotPathParams rp = humanoid_params();
  rp.estop = "gpio";
  const stream::SkeletonInfo sk = humanoid_skeleton();
  auto r = engine::RobotPath::create(rp, sk, 50.0);
  ASSERT_TRUE(r) << r.message();
  // A NaN frame must reach safety as "no fresh frame": motors stay off, targets finite.
  std::vector<float> joints(sk.joint_names.size() * 3, std::numeric_limits<float>::quiet_NaN());
  transports::OutputFrame o;
  o.human_joints = joints;
  o.t_mono_ns = 1'000'000'000;
  (*r)->process(o);
  ASSERT_EQ(o.robot_position.size(), o.robot_joint_names.size());
  ASSERT_GT(o.robot_position.size(), 0u);
  for (float v : o.robot_position) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(o.has_flag(transports::kFlagEstop));
  EXPECT_FALSE((*r)->motors_enabled());
  // Without /dev/gpiochip* the backend fails and the path says motors are blocked.
  if (access("/dev/gpiochip0", F_OK) != 0) {
    EXPECT_NE((*r)->summary().find("MOTORS BLOCKED"), std::string::npos) << (*r)->summary();
  }
}
