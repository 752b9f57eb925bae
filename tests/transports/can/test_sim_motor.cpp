#include <gtest/gtest.h>

#include <cmath>

#include "transports/can/sim_motor.hpp"

using namespace anim::transports::can;

namespace {
CanJointConfig joint() {
  CanJointConfig j;
  j.name = "j";
  j.can_id = 5;
  j.sim_inertia = 0.05f;
  j.sim_friction = 0.05f;
  return j;
}
}  // namespace

TEST(SimMotor, IgnoresCommandsUntilEnabledAndRepliesToEverything) {
  SimMotor m(joint(), MitVariant::kCubeMars, 0);
  CanFrame reply;
  ASSERT_TRUE(m.handle(encode_command(5, {1.f, 0.f, 50.f, 1.f, 0.f}, {}).frame, &reply));
  EXPECT_EQ(m.stats().ignored, 1u);
  m.step(0.5);
  EXPECT_NEAR(m.position(), 0.f, 1e-6);  // disabled: no torque
  ASSERT_TRUE(m.handle(special_frame(5, MitSpecial::kEnter), &reply));
  EXPECT_TRUE(m.enabled());
  EXPECT_EQ(reply.id, 0u);  // CubeMars replies to the master id
  auto r = parse_reply(reply, MitVariant::kCubeMars, {});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->motor_id, 5);
  EXPECT_FALSE(m.handle(encode_command(6, {}, {}).frame, &reply));  // another motor's id
}

TEST(SimMotor, PdTrackingConvergesAndTorqueIsLimited) {
  SimMotor m(joint(), MitVariant::kCubeMars, 0);
  CanFrame reply;
  m.handle(special_frame(5, MitSpecial::kEnter), &reply);
  m.handle(encode_command(5, {1.f, 0.f, 50.f, 2.f, 0.f}, {}).frame, &reply);
  for (int i = 0; i < 2000; ++i) m.step(0.001);
  EXPECT_NEAR(m.position(), 1.f, 0.01f);
  EXPECT_NEAR(m.velocity(), 0.f, 0.01f);
  // A huge step with high gain saturates at t_max (18 Nm) instead of producing 500*10 Nm.
  m.handle(encode_command(5, {11.f, 0.f, 500.f, 0.f, 0.f}, {}).frame, &reply);
  m.step(0.001);
  EXPECT_NEAR(m.torque(), 18.f, 1e-3);
  EXPECT_GT(m.stats().saturated_torque_steps, 0u);
  auto r = parse_reply(reply, MitVariant::kCubeMars, {});
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->p, 1.f, 0.02f);  // reply carries the state at receipt
  EXPECT_GT(m.stats().err_max, 9.f);
  m.handle(special_frame(5, MitSpecial::kSetZero), &reply);
  EXPECT_NEAR(m.position(), 0.f, 1e-6);
  m.handle(special_frame(5, MitSpecial::kExit), &reply);
  EXPECT_FALSE(m.enabled());
}

TEST(SimMotor, DamiaoRepliesOnMasterIdWithStatus) {
  CanJointConfig j = joint();
  j.reply_id = 0x15;
  SimMotor m(j, MitVariant::kDamiao, 0);
  CanFrame reply;
  m.handle(special_frame(5, MitSpecial::kEnter), &reply);
  EXPECT_EQ(reply.id, 0x15u);
  EXPECT_EQ(reply.data[0], 0x15);  // id 5 | enabled(1) << 4
  auto r = parse_reply(reply, MitVariant::kDamiao, {});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->motor_id, 5);
  EXPECT_EQ(r->error, 1);
}
