// Joint limits from URDF / arrays / TOML, and config errors that name the key and the line.
#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "runtime/safety/fake_gpio.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "runtime/safety/safety_params.hpp"

namespace anim::safety {
namespace {

const char* kUrdf = R"(<?xml version="1.0"?>
<robot name="mini">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <joint name="hip" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="2.0" effort="88" velocity="32"/></joint>
  <joint name="wheel" type="continuous"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/>
    <limit effort="5" velocity="12"/></joint>
  <joint name="slide" type="prismatic"><parent link="l2"/><child link="l3"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="100" velocity="0.5"/></joint>
  <joint name="fixed" type="fixed"><parent link="l3"/><child link="l4"/></joint>
</robot>)";

std::vector<JointLimits> mini_limits() {
  auto model = urdf::parseURDF(kUrdf);
  EXPECT_TRUE(model);
  auto r = limits_from_urdf(*model, std::vector<std::string>{"hip", "wheel", "slide"});
  EXPECT_TRUE(r.ok()) << r.message();
  return r.ok() ? r.value() : std::vector<JointLimits>{};
}

const char* kToml = R"(
[safety]
rate_hz = 100
watchdog_timeout_s = 0.15
position_margin = 0.1
[safety.default_limits]
max_velocity = 3.0
max_acceleration = 30
max_jerk = 600
[safety.joint_limits.hip]
max_velocity = 5.0
max_jerk = 900.0
[safety.joint_limits.slide]
has_position_limits = true
min_position = 0.05
max_position = 0.28
[safety.monitor]
window_frames = 27
reference_per_frame3 = 0.0164
reference_fps = 30
threshold_multiple = 2.5
[safety.gpio]
enabled = true
chip = "gpiochip3"
estop_line = 4
enable_line = 5
)";

TEST(SafetyConfig, UrdfLimitsAreRead) {
  auto l = mini_limits();
  ASSERT_EQ(l.size(), 3u);
  EXPECT_TRUE(l[0].has_position_limits);
  EXPECT_DOUBLE_EQ(l[0].min_position, -1.5);
  EXPECT_DOUBLE_EQ(l[0].max_position, 2.0);
  EXPECT_DOUBLE_EQ(l[0].max_velocity, 32.0);
  EXPECT_DOUBLE_EQ(l[0].max_effort, 88.0);
  EXPECT_FALSE(l[0].has_acceleration_limits);
  EXPECT_FALSE(l[1].has_position_limits);  // continuous
  EXPECT_DOUBLE_EQ(l[1].max_velocity, 12.0);
  EXPECT_DOUBLE_EQ(l[2].max_position, 0.3);
  // All movable joints when no names are given; fixed joints are not joints for us.
  auto model = urdf::parseURDF(kUrdf);
  auto all = limits_from_urdf(*model);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 3u);
  auto bad = limits_from_urdf(*model, std::vector<std::string>{"nope"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("'nope'"), std::string::npos);
}

TEST(SafetyConfig, TomlOverridesUrdfAndFillsDefaults) {
  auto r = parse_safety_config(kToml, "test.toml", mini_limits());
  ASSERT_TRUE(r.ok()) << r.message();
  const SafetyParams& p = *r;
  EXPECT_DOUBLE_EQ(p.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(p.watchdog_timeout_s, 0.15);
  ASSERT_EQ(p.joints.size(), 3u);
  EXPECT_EQ(p.joints[0].name, "hip");
  EXPECT_DOUBLE_EQ(p.joints[0].max_velocity, 5.0);       // TOML beats URDF
  EXPECT_DOUBLE_EQ(p.joints[0].max_acceleration, 30.0);  // default fills the gap
  EXPECT_DOUBLE_EQ(p.joints[0].max_jerk, 900.0);
  EXPECT_DOUBLE_EQ(p.joints[0].min_position, -1.4);  // margin applied
  EXPECT_DOUBLE_EQ(p.joints[0].max_position, 1.9);
  EXPECT_DOUBLE_EQ(p.joints[1].max_velocity, 12.0);  // URDF kept
  EXPECT_FALSE(p.joints[1].has_position_limits);
  EXPECT_NEAR(p.joints[2].min_position, 0.15, 1e-12);  // TOML range, then margin
  EXPECT_NEAR(p.joints[2].max_position, 0.18, 1e-12);
  EXPECT_EQ(p.monitor_output.window_frames, 27);
  EXPECT_DOUBLE_EQ(p.monitor_output.threshold_multiple, 2.5);
  EXPECT_EQ(p.monitor_input.window_frames, 27);  // input monitor defaults to the output's
  EXPECT_TRUE(p.gpio.enabled);
  EXPECT_EQ(p.gpio.chip, "gpiochip3");
  EXPECT_EQ(p.gpio.enable_line, 5);
}

TEST(SafetyConfig, JointOrderWithoutUrdf) {
  const char* t = R"([safety]
joint_order = ["a", "b"]
[safety.default_limits]
max_velocity = 1
max_acceleration = 2
max_jerk = 3
[safety.joint_limits.b]
min_position = -1
max_position = 1
)";
  auto r = parse_safety_config(t, "x.toml");
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->joints.size(), 2u);
  EXPECT_EQ(r->joints[1].name, "b");
  EXPECT_TRUE(r->joints[1].has_position_limits);
  EXPECT_FALSE(r->joints[0].has_position_limits);
}

struct BadCase {
  const char* toml;
  const char* must_contain[3];
};

TEST(SafetyConfig, ErrorsNameKeyAndLine) {
  const BadCase cases[] = {
      {"[safety]\nrate_hz = 50\nmax_velocty = 3\n",
       {"bad.toml:3", "safety.max_velocty", "unknown key"}},
      {"[safety]\nrate_hz = \"fast\"\n", {"bad.toml:2", "safety.rate_hz", "number"}},
      {"[safety]\njoint_order=[\"a\"]\n[safety.joint_limits.a]\nmin_position = 0\n",
       {"bad.toml:4", "max_position", "go together"}},
      {"[safety]\njoint_order=[\"a\"]\n[safety.joint_limits.zz]\nmax_velocity = 1\n",
       {"bad.toml:3", "zz", "not in the joint order"}},
      {"[safety]\njoint_order=[\"a\"]\n[safety.joint_limits.a]\nmax_velocity = -1\n",
       {"bad.toml:4", "max_velocity", "> 0"}},
      {"[safety]\nrate_hz = [1,\n", {"bad.toml:", "TOML syntax error", ""}},
      {"[other]\nx = 1\n", {"no [safety] section", "", ""}},
      {"[safety]\njoint_order=[\"a\"]\n[safety.default_limits]\nmax_velocity=1\nmax_acceleration="
       "1\n",
       {"joint 'a'", "max_jerk", ""}},
      {"[safety]\njoint_order=[\"a\", \"a\"]\n", {"bad.toml:2", "listed twice", ""}},
      {"[safety]\njoint_order=[\"a\"]\nposition_margin = "
       "2\n[safety.default_limits]\nmax_velocity=1\n"
       "max_acceleration=1\nmax_jerk=1\n[safety.joint_limits.a]\nmin_position=-1\nmax_position=1\n",
       {"bad.toml:3", "position_margin", "no range"}},
      // A negative margin would widen the URDF's position limits.
      {"[safety]\njoint_order=[\"a\"]\nposition_margin = -0.1\n[safety.default_limits]\n"
       "max_velocity=1\nmax_acceleration=1\nmax_jerk=1\n",
       {"bad.toml:3", "position_margin", ">= 0"}},
      {"[safety]\njoint_order=[\"a\"]\n[safety.gpio]\nenabled = true\n[safety.default_limits]\n"
       "max_velocity=1\nmax_acceleration=1\nmax_jerk=1\n",
       {"safety.gpio", "estop_line", ""}},
      // Used to wrap to 17 instead of failing.
      {"[safety]\njoint_order=[\"a\"]\n[safety.default_limits]\n"
       "max_velocity=1\nmax_acceleration=1\nmax_jerk=1\n[safety.gpio]\nestop_line = 4294967313\n",
       {"bad.toml:8", "safety.gpio.estop_line", "out of range"}},
  };
  for (const auto& c : cases) {
    auto r = parse_safety_config(c.toml, "bad.toml");
    ASSERT_FALSE(r.ok()) << c.toml;
    for (const char* s : c.must_contain) {
      EXPECT_NE(r.message().find(s), std::string::npos)
          << "message: " << r.message() << "\nwanted: " << s;
    }
  }
}

TEST(SafetyConfig, HasFlagFalseDisablesAUrdfLimit) {
  const char* t =
      "[safety]\n[safety.default_limits]\nmax_acceleration=1\nmax_jerk=1\n"
      "[safety.joint_limits.wheel]\nhas_velocity_limits = false\n";
  auto r = parse_safety_config(t, "f.toml", mini_limits());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("joint 'wheel'"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("max_velocity"), std::string::npos) << r.message();
  // A default velocity does not refill a limit the joint explicitly removed: the limiter needs
  // one, so the removal itself is the error, at its line.
  const std::string with_default =
      "[safety]\n[safety.default_limits]\nmax_velocity=1\nmax_acceleration=1\nmax_jerk=1\n"
      "[safety.joint_limits.wheel]\nhas_velocity_limits = false\n";
  auto d = parse_safety_config(with_default, "f.toml", mini_limits());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.message().find("f.toml:7"), std::string::npos) << d.message();
  EXPECT_NE(d.message().find("safety.joint_limits.wheel.has_velocity_limits"), std::string::npos)
      << d.message();
}

// A joint_order entry the URDF does not have (a typo) used to be accepted without its URDF
// limits; found by fuzz_safety_config.
TEST(SafetyConfig, JointOrderNameMustBeInTheUrdf) {
  const char* t =
      "[safety]\njoint_order = [\"hip\", \"wheeel\"]\n"
      "[safety.default_limits]\nmax_velocity=1\nmax_acceleration=1\nmax_jerk=1\n";
  auto r = parse_safety_config(t, "f.toml", mini_limits());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("f.toml:2"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("'wheeel' is not in the URDF"), std::string::npos) << r.message();
}

// [safety.default_limits] min/max_position used to be parsed and then dropped, so a joint with
// no range of its own was unlimited although the config gave one.
TEST(SafetyConfig, DefaultPositionRangeFillsJointsWithoutOne) {
  const char* t = R"([safety]
rate_hz = 100
joint_order = ["a", "b"]
position_margin = 0.1
[safety.default_limits]
min_position = -1
max_position = 1
max_velocity = 10
max_acceleration = 100
max_jerk = 2000
[safety.joint_limits.b]
min_position = -2
max_position = 2
)";
  auto r = parse_safety_config(t, "d.toml");
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->joints.size(), 2u);
  EXPECT_TRUE(r->joints[0].has_position_limits);
  EXPECT_NEAR(r->joints[0].min_position, -0.9, 1e-12);  // default range, then margin
  EXPECT_NEAR(r->joints[0].max_position, 0.9, 1e-12);
  EXPECT_NEAR(r->joints[1].min_position, -1.9, 1e-12);  // the joint's own range wins
  EXPECT_NEAR(r->joints[1].max_position, 1.9, 1e-12);

  // And the layer enforces it: a target far beyond the range ends on the (margined) limit.
  SafetyLayer layer;
  ASSERT_TRUE(layer.configure(*r).is_ok());
  FakeEStopInput estop;
  FakeEnableOutput enable;
  ASSERT_TRUE(enable.open().is_ok());
  layer.attach_io(&estop, &enable);
  ASSERT_TRUE(layer.set_positions(std::vector<double>{0.0, 0.0}).is_ok());
  layer.request_enable();
  const double targets[2] = {5.0, 5.0};
  double max_a = -1e9, max_b = -1e9;
  for (int k = 1; k <= 300; ++k) {
    const SafetyOutput out = layer.update(targets, 2, 10.0 + k * 0.01);
    max_a = std::max(max_a, out.positions[0]);
    max_b = std::max(max_b, out.positions[1]);
  }
  EXPECT_NEAR(max_a, 0.9, 1e-6);  // reaches the limit (so the check below can fail) ...
  EXPECT_LE(max_a, 0.9 + 1e-9);   // ... and never passes it
  EXPECT_NEAR(max_b, 1.9, 1e-6);
}

TEST(SafetyConfig, DefaultPositionRangeRanksBelowTheUrdfAndCanBeOptedOutOf) {
  const char* t =
      "[safety]\n[safety.default_limits]\nmin_position = -0.5\nmax_position = 0.5\n"
      "max_acceleration = 30\nmax_jerk = 600\n";
  auto r = parse_safety_config(t, "u.toml", mini_limits());
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->joints.size(), 3u);
  EXPECT_DOUBLE_EQ(r->joints[0].min_position, -1.5);  // hip: URDF range kept
  EXPECT_DOUBLE_EQ(r->joints[0].max_position, 2.0);
  EXPECT_TRUE(r->joints[1].has_position_limits);  // wheel: continuous in the URDF
  EXPECT_DOUBLE_EQ(r->joints[1].min_position, -0.5);
  EXPECT_DOUBLE_EQ(r->joints[1].max_position, 0.5);
  EXPECT_DOUBLE_EQ(r->joints[2].max_position, 0.3);  // slide: URDF range kept

  // `has_position_limits = false` on a joint keeps it unlimited instead of taking the default.
  const std::string opt_out = std::string(t) +
                              "[safety.joint_limits.wheel]\nhas_position_limits = false\n"
                              "[safety.joint_limits.hip]\nhas_position_limits = false\n";
  auto o = parse_safety_config(opt_out, "u.toml", mini_limits());
  ASSERT_TRUE(o.ok()) << o.message();
  EXPECT_FALSE(o->joints[0].has_position_limits);
  EXPECT_FALSE(o->joints[1].has_position_limits);
  EXPECT_TRUE(o->joints[2].has_position_limits);
}

TEST(SafetyConfig, DefaultLimitFlagWithoutValueIsAnError) {
  const char* t =
      "[safety]\njoint_order = [\"a\"]\n[safety.default_limits]\nmax_velocity = 1\n"
      "max_acceleration = 1\nmax_jerk = 1\nhas_position_limits = true\n";
  auto r = parse_safety_config(t, "f.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("f.toml:7"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("safety.default_limits.has_position_limits"), std::string::npos)
      << r.message();
  EXPECT_NE(r.message().find("min_position and max_position"), std::string::npos) << r.message();
}

TEST(SafetyConfig, ArraysConstructor) {
  std::vector<std::string> names = {"a", "b"};
  std::vector<double> lo = {-1, NAN}, hi = {1, NAN}, vel = {2, 0};
  auto r = limits_from_arrays(names, lo, hi, vel);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_TRUE((*r)[0].has_position_limits);
  EXPECT_FALSE((*r)[1].has_position_limits);
  EXPECT_TRUE((*r)[0].has_velocity_limits);
  EXPECT_FALSE((*r)[1].has_velocity_limits);
  std::vector<double> short_vel = {1};
  EXPECT_FALSE(limits_from_arrays(names, lo, hi, short_vel).ok());
  std::vector<double> lo2 = {2, 0}, hi2 = {1, 1};
  auto bad = limits_from_arrays(names, lo2, hi2, vel);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("'a'"), std::string::npos);
}

TEST(SafetyConfig, UrdfFileKeepsFileOrder) {
  // Joints deliberately not in name order, a commented-out joint and a <transmission> whose
  // nested <joint> must not count.
  const char* xml = R"(<?xml version="1.0"?>
<robot name="order">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/>
  <!-- <joint name="ghost" type="revolute"/> -->
  <joint name="zeta" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="alpha" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name='mid' type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/></joint>
  <transmission name="t"><joint name="alpha"><hardwareInterface>x</hardwareInterface></joint></transmission>
</robot>)";
  const auto path = (std::filesystem::temp_directory_path() / "anim_safety_order.urdf").string();
  { std::ofstream(path) << xml; }
  auto r = limits_from_urdf_file(path);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].name, "zeta");
  EXPECT_EQ((*r)[1].name, "alpha");
  EXPECT_EQ((*r)[2].name, "mid");
}

TEST(SafetyConfig, ShippedDefaultWorksWithTheRealG1) {
  const std::string urdf = std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/g1_29dof.urdf";
  if (!std::filesystem::exists(urdf)) GTEST_SKIP() << "no " << urdf;
  auto lim = limits_from_urdf_file(urdf);
  ASSERT_TRUE(lim.ok()) << lim.message();
  ASSERT_EQ(lim->size(), 29u);
  EXPECT_EQ((*lim)[0].name, "left_hip_pitch_joint");  // file (= vendor) order
  EXPECT_EQ((*lim)[3].name, "left_knee_joint");
  auto p = load_safety_config(std::string(ANIM_SOURCE_DIR) + "/config/safety/default.toml", *lim);
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_EQ(p->joints.size(), 29u);
  for (const auto& j : p->joints) {
    EXPECT_TRUE(j.has_position_limits) << j.name;
    EXPECT_GE(j.max_velocity, 6.0) << j.name;
  }
  SafetyLayer layer;
  EXPECT_TRUE(layer.configure(*p).is_ok());
  EXPECT_FALSE(load_safety_config("/nonexistent/x.toml").ok());
  EXPECT_FALSE(limits_from_urdf_file("/nonexistent/x.urdf").ok());
}

// H1 has no waist_yaw_joint: default.toml's override is refused for it (a misspelt joint name
// must not drop a limit silently), and the shipped H1 file loads.
TEST(SafetyConfig, ShippedH1FileWorksWithTheRealH1) {
  const std::string urdf = std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/h1.urdf";
  if (!std::filesystem::exists(urdf)) GTEST_SKIP() << "no " << urdf;
  auto lim = limits_from_urdf_file(urdf);
  ASSERT_TRUE(lim.ok()) << lim.message();
  auto wrong =
      load_safety_config(std::string(ANIM_SOURCE_DIR) + "/config/safety/default.toml", *lim);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("waist_yaw_joint"), std::string::npos) << wrong.message();
  auto p = load_safety_config(std::string(ANIM_SOURCE_DIR) + "/config/safety/h1.toml", *lim);
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_EQ(p->joints.size(), lim->size());
  for (const auto& j : p->joints) {
    EXPECT_TRUE(j.has_position_limits) << j.name;
    if (j.name == "torso_joint") {
      EXPECT_DOUBLE_EQ(j.max_velocity, 6.0);  // the softened waist
    }
  }
  SafetyLayer layer;
  EXPECT_TRUE(layer.configure(*p).is_ok());
}

}  // namespace
}  // namespace anim::safety
