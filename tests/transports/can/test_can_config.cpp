#include <gtest/gtest.h>

#include "transports/can/can_config.hpp"

using namespace anim::transports::can;

TEST(CanConfig, LoadsTheG1Map) {
  auto c = load_robot_can_config(std::string(ANIM_SOURCE_DIR) + "/config/robots/g1_can.toml");
  ASSERT_TRUE(c) << c.message();
  EXPECT_EQ(c->joints.size(), 29u);
  EXPECT_EQ(c->protocol, MitVariant::kCubeMars);
  const int knee = c->joint_index("left_knee_joint");
  ASSERT_GE(knee, 0);
  const auto& j = c->joints[static_cast<std::size_t>(knee)];
  EXPECT_EQ(j.can_id, 0x04u);
  EXPECT_FLOAT_EQ(j.ranges.t_max, 139.f);
  EXPECT_FLOAT_EQ(j.ranges.t_min, -139.f);
  EXPECT_FLOAT_EQ(j.ranges.v_max, 20.f);
  EXPECT_FLOAT_EQ(j.kp, 150.f);
  EXPECT_EQ(c->buses.size(), 1u);
  EXPECT_EQ(c->buses[0].second, "sim:robot");
  EXPECT_EQ(c->joint_for_command(0, 0x04), knee);
}

TEST(CanConfig, LayersDefaultsModelsAndJointKeys) {
  auto c = parse_robot_can_config(R"(
protocol = "damiao"
[buses]
legs = "sim:legs"
arms = "socketcan:can1"
[models.dm4310]
p = 12.5
v = 30
t = 10
[defaults]
model = "dm4310"
kp = 20
kd = 0.5
bus = "arms"
[[joints]]
name = "a"
id = 1
[[joints]]
name = "b"
id = 0x02
reply_id = 0x102
bus = "legs"
t_max = 5
kp = 30
sign = -1
offset = 0.25
)",
                                  "mem.toml");
  ASSERT_TRUE(c) << c.message();
  ASSERT_EQ(c->joints.size(), 2u);
  EXPECT_EQ(c->joints[0].reply_id, 0x11u);  // Damiao default: id + 0x10
  // [buses] keys are kept in sorted order: arms = 0, legs = 1.
  EXPECT_EQ(c->joints[0].bus, 0u);
  EXPECT_FLOAT_EQ(c->joints[0].kp, 20.f);
  EXPECT_EQ(c->joints[1].reply_id, 0x102u);
  EXPECT_EQ(c->joints[1].bus, 1u);
  EXPECT_FLOAT_EQ(c->joints[1].ranges.t_max, 5.f);
  EXPECT_FLOAT_EQ(c->joints[1].ranges.t_min, -10.f);
  EXPECT_FLOAT_EQ(c->joints[1].kp, 30.f);
  const auto m = joint_to_motor(c->joints[1], 1.0f, 2.0f, 3.0f, 30.f, 0.5f);
  EXPECT_FLOAT_EQ(m.p, -0.75f);
  EXPECT_FLOAT_EQ(m.v, -2.f);
  EXPECT_FLOAT_EQ(m.t_ff, -3.f);
  float q = 0;
  motor_to_joint(c->joints[1], m.p, 0, 0, &q, nullptr, nullptr);
  EXPECT_FLOAT_EQ(q, 1.0f);
  CanFrame reply;
  reply.id = 0x102;
  reply.len = 8;
  EXPECT_EQ(c->joint_for_reply(1, reply), 1);
  EXPECT_EQ(c->joint_for_reply(0, reply), -1);
}

TEST(CanConfig, ErrorsNameTheProblem) {
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {
      {"[[joints]]\nname = \"a\"\n", "joints[0].id is required"},
      {"[[joints]]\nname = \"a\"\nid = -1\n", "joints[0].id"},
      {"[[joints]]\nname = \"a\"\nid = 1\n[[joints]]\nname = \"a\"\nid = 2\n",
       "duplicate joint 'a'"},
      {"[[joints]]\nname = \"a\"\nid = 1\n[[joints]]\nname = \"b\"\nid = 1\n", "already used"},
      {"[[joints]]\nname = \"a\"\nid = 1\nmodel = \"x\"\n", "model 'x' is not defined"},
      {"[[joints]]\nname = \"a\"\nid = 1\nbus = \"nope\"\n", "bus 'nope' is not defined"},
      {"[[joints]]\nname = \"a\"\nid = 1\nkp = 9000\n", "kp/kd outside"},
      {"[[joints]]\nname = \"a\"\nid = 1\np_min = 3\np_max = 1\n", "p_min must be < p_max"},
      {"[[joints]]\nname = \"a\"\nid = 1\nkp = \"x\"\n",
       "joints[0].kp (line 4): expected a number"},
      {"protocol = \"canopen\"\n[[joints]]\nname = \"a\"\nid = 1\n", "protocol (line 1)"},
      {"master_id = 1\n[[joints]]\nname = \"a\"\nid = 1\n", "collides"},
      {"robot = \n", "bad.toml:1"},
      {"robot = \"x\"\n", "at least one [[joints]]"},
      // Found by fuzz_can_config: values beyond float range, spans that overflow, float ids.
      {"[[joints]]\nname = \"a\"\nid = 1\np = 1e39\n", "joints[0].p (line 4): expected a number"},
      {"[[joints]]\nname = \"a\"\nid = 1\np_min = -3e38\np_max = 3e38\n", "span below"},
      // A finite span whose product with 2^16 overflows float (CI fuzz run, session 3).
      {"[[joints]]\nname = \"a\"\nid = 1\np_min = -3.5e34\n", "span below"},
      {"[[joints]]\nname = \"a\"\nid = 1e34\n", "joints[0].id"},
  };
  for (const auto& c : cases) {
    auto r = parse_robot_can_config(c.text, "bad.toml");
    ASSERT_FALSE(r) << c.text;
    EXPECT_NE(r.message().find(c.expect), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("bad.toml"), std::string::npos) << r.message();
  }
  EXPECT_FALSE(load_robot_can_config("/nonexistent/x.toml"));
}
