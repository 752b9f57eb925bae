// Golden frames computed by hand from the packing table in ecosystem-conventions.md §1.1
// (u = trunc((x - min) * (2^bits - 1) / (max - min)), big-endian bit fields p16 v12 kp12 kd12 t12).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "transports/can/mit_codec.hpp"

using namespace anim::transports::can;

namespace {
std::array<std::uint8_t, 8> bytes(const CanFrame& f) {
  std::array<std::uint8_t, 8> b{};
  for (int i = 0; i < 8; ++i) b[i] = f.data[i];
  return b;
}
using B = std::array<std::uint8_t, 8>;
const MitRanges kAk809{};  // p +-12.5, v +-50, kp 0..500, kd 0..5, t +-18
}  // namespace

TEST(MitCodec, ZeroCommandIsMidScale) {
  // p: 12.5*65535/25 = 32767.5 -> 0x7FFF; v: 50*4095/100 = 2047.5 -> 0x7FF; t: 0x7FF.
  const auto e = encode_command(0x01, {0.f, 0.f, 0.f, 0.f, 0.f}, kAk809);
  EXPECT_EQ(e.frame.id, 0x01u);
  EXPECT_EQ(e.frame.len, 8);
  EXPECT_EQ(bytes(e.frame), (B{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}));
  EXPECT_EQ(e.saturated, 0);
}

TEST(MitCodec, ExtremesAreAllOnesAndAllZeros) {
  EXPECT_EQ(bytes(encode_command(2, {12.5f, 50.f, 500.f, 5.f, 18.f}, kAk809).frame),
            (B{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}));
  EXPECT_EQ(bytes(encode_command(2, {-12.5f, -50.f, 0.f, 0.f, -18.f}, kAk809).frame),
            (B{0, 0, 0, 0, 0, 0, 0, 0}));
}

TEST(MitCodec, MixedValuesGolden) {
  // p=1: 13.5*65535/25 = 35388.9 -> 0x8A3C     v=-2: 48*4095/100 = 1965.6 -> 0x7AD
  // kp=50: 409.5 -> 0x199   kd=1.5: 1228.5 -> 0x4CC   t=3: 21*4095/36 = 2388.75 -> 0x954
  const auto e = encode_command(0x7F, {1.f, -2.f, 50.f, 1.5f, 3.f}, kAk809);
  EXPECT_EQ(bytes(e.frame), (B{0x8A, 0x3C, 0x7A, 0xD1, 0x99, 0x4C, 0xC9, 0x54}));
  EXPECT_EQ(e.frame.id, 0x7Fu);
}

TEST(MitCodec, DecodeGoldenFrame) {
  CanFrame f;
  f.id = 1;
  f.len = 8;
  const B b{0x8A, 0x3C, 0x7A, 0xD1, 0x99, 0x4C, 0xC9, 0x54};
  for (int i = 0; i < 8; ++i) f.data[i] = b[i];
  auto c = decode_command(f, kAk809);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->p, 35388 * 25.0 / 65535 - 12.5, 1e-5);
  EXPECT_NEAR(c->v, 1965 * 100.0 / 4095 - 50, 1e-4);
  EXPECT_NEAR(c->kp, 409 * 500.0 / 4095, 1e-3);
  EXPECT_NEAR(c->kd, 1228 * 5.0 / 4095, 1e-5);
  EXPECT_NEAR(c->t_ff, 2388 * 36.0 / 4095 - 18, 1e-4);
}

TEST(MitCodec, SaturatesInsteadOfWrapping) {
  const auto hi = encode_command(1, {20.f, 0.f, 0.f, 0.f, 0.f}, kAk809);
  EXPECT_EQ(hi.saturated, kSatP);
  EXPECT_EQ(hi.frame.data[0], 0xFF);
  EXPECT_EQ(hi.frame.data[1], 0xFF);
  const auto lo = encode_command(1, {-20.f, -60.f, -1.f, 9.f, 100.f}, kAk809);
  EXPECT_EQ(lo.saturated, kSatP | kSatV | kSatKp | kSatKd | kSatT);
  auto d = decode_command(lo.frame, kAk809);
  ASSERT_TRUE(d);
  EXPECT_FLOAT_EQ(d->p, -12.5f);
  EXPECT_FLOAT_EQ(d->v, -50.f);
  EXPECT_FLOAT_EQ(d->kp, 0.f);
  EXPECT_FLOAT_EQ(d->kd, 5.f);
  EXPECT_FLOAT_EQ(d->t_ff, 18.f);
}

TEST(MitCodec, NonFiniteIsFlagged) {
  const auto e = encode_command(1, {NAN, 0.f, 10.f, 1.f, INFINITY}, kAk809);
  EXPECT_TRUE(e.saturated & kSatNonFinite);
  EXPECT_TRUE(e.saturated & kSatP);
  EXPECT_TRUE(e.saturated & kSatT);
  auto d = decode_command(e.frame, kAk809);
  ASSERT_TRUE(d);
  EXPECT_NEAR(d->p, 0.f, quantum(-12.5f, 12.5f, 16));  // NaN encodes as (clamped) zero
}

// The codec is public API: even a span the config loader refuses must not overflow into UB.
TEST(MitCodec, HugeSpanStaysDefined) {
  const float lo = -3.5e34f, hi = 12.5f;
  EXPECT_EQ(float_to_uint(hi, lo, hi, 16, nullptr), 65535u);
  EXPECT_EQ(float_to_uint(lo, lo, hi, 16, nullptr), 0u);
  EXPECT_NEAR(static_cast<double>(float_to_uint(0.f, lo, hi, 16, nullptr)), 65535.0, 1.0);
  EXPECT_TRUE(std::isfinite(uint_to_float(65535u, lo, hi, 16)));
  EXPECT_TRUE(std::isfinite(uint_to_float(65535u, -3e38f, 3e38f, 16)));
}

TEST(MitCodec, RoundTripWithinOneQuantum) {
  std::mt19937 rng(42);
  MitRanges r;
  r.p_min = -95.5f;
  r.p_max = 95.5f;
  r.v_min = -8.f;
  r.v_max = 8.f;
  r.t_min = -144.f;
  r.t_max = 144.f;
  for (const MitRanges& rr : {kAk809, r}) {
    std::uniform_real_distribution<float> up(rr.p_min, rr.p_max), uv(rr.v_min, rr.v_max),
        ukp(rr.kp_min, rr.kp_max), ukd(rr.kd_min, rr.kd_max), ut(rr.t_min, rr.t_max);
    for (int i = 0; i < 2000; ++i) {
      const MitCommand c{up(rng), uv(rng), ukp(rng), ukd(rng), ut(rng)};
      const auto e = encode_command(5, c, rr);
      ASSERT_EQ(e.saturated, 0);
      const auto d = decode_command(e.frame, rr);
      ASSERT_TRUE(d);
      // Truncation: decoded <= true value, and within one step (plus float rounding).
      EXPECT_NEAR(d->p, c.p, quantum(rr.p_min, rr.p_max, 16) * 1.001f);
      EXPECT_NEAR(d->v, c.v, quantum(rr.v_min, rr.v_max, 12) * 1.001f);
      EXPECT_NEAR(d->kp, c.kp, quantum(rr.kp_min, rr.kp_max, 12) * 1.001f);
      EXPECT_NEAR(d->kd, c.kd, quantum(rr.kd_min, rr.kd_max, 12) * 1.001f);
      EXPECT_NEAR(d->t_ff, c.t_ff, quantum(rr.t_min, rr.t_max, 12) * 1.001f);
    }
  }
}

TEST(MitCodec, SpecialFrames) {
  const auto f = special_frame(0x03, MitSpecial::kEnter);
  EXPECT_EQ(bytes(f), (B{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}));
  EXPECT_EQ(bytes(special_frame(3, MitSpecial::kExit))[7], 0xFD);
  EXPECT_EQ(bytes(special_frame(3, MitSpecial::kSetZero))[7], 0xFE);
  EXPECT_EQ(as_special(f), MitSpecial::kEnter);
  EXPECT_FALSE(decode_command(f, kAk809));  // a special frame is not a command
  // All-ones command (max values) is a command, not a special frame.
  const auto maxed = encode_command(3, {12.5f, 50.f, 500.f, 5.f, 18.f}, kAk809).frame;
  EXPECT_FALSE(as_special(maxed));
  EXPECT_TRUE(decode_command(maxed, kAk809));
}

TEST(MitCodec, KatzReplyGolden) {
  MitReply r;
  r.motor_id = 3;
  const auto f = encode_reply(0x000, MitVariant::kKatz, r, kAk809);
  ASSERT_EQ(f.len, 6);
  const std::array<std::uint8_t, 6> want{0x03, 0x7F, 0xFF, 0x7F, 0xF7, 0xFF};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.data[i], want[i]) << i;
}

TEST(MitCodec, ParseCubeMarsEightByteReply) {
  CanFrame f;
  f.id = 0;
  f.len = 8;
  const B b{0x01, 0x80, 0x00, 0x80, 0x08, 0x00, 0x28, 0x02};
  for (int i = 0; i < 8; ++i) f.data[i] = b[i];
  auto r = parse_reply(f, MitVariant::kCubeMars, kAk809);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->motor_id, 1);
  EXPECT_NEAR(r->p, 32768 * 25.0 / 65535 - 12.5, 1e-6);
  EXPECT_NEAR(r->v, 2048 * 100.0 / 4095 - 50, 1e-5);
  EXPECT_NEAR(r->t, 2048 * 36.0 / 4095 - 18, 1e-5);
  EXPECT_TRUE(r->has_temperature);
  EXPECT_EQ(r->temperature, 40);
  EXPECT_EQ(r->error, 2);  // over-current
  // The 6-byte Katz layout parses with the same function, without temperature.
  f.len = 6;
  r = parse_reply(f, MitVariant::kCubeMars, kAk809);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->has_temperature);
  f.len = 7;
  EXPECT_FALSE(parse_reply(f, MitVariant::kCubeMars, kAk809));
}

TEST(MitCodec, DamiaoReplyLayout) {
  MitRanges dm4310;
  dm4310.v_min = -30.f;
  dm4310.v_max = 30.f;
  dm4310.t_min = -10.f;
  dm4310.t_max = 10.f;
  MitReply r;
  r.motor_id = 3;
  r.error = 1;  // enabled
  r.p = 1.0f;
  r.v = -2.0f;
  r.t = 0.5f;
  r.temperature = 41;
  r.rotor_temperature = 45;
  const auto f = encode_reply(0x13, MitVariant::kDamiao, r, dm4310);
  EXPECT_EQ(f.id, 0x13u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 0x13);  // id 3 | status 1 << 4
  EXPECT_EQ(f.data[1], 0x8A);  // p=1 -> 0x8A3C as in the command golden
  EXPECT_EQ(f.data[2], 0x3C);
  EXPECT_EQ(f.data[6], 41);
  EXPECT_EQ(f.data[7], 45);
  auto p = parse_reply(f, MitVariant::kDamiao, dm4310);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->motor_id, 3);
  EXPECT_EQ(p->error, 1);
  EXPECT_NEAR(p->p, 1.0f, quantum(-12.5f, 12.5f, 16));
  EXPECT_NEAR(p->v, -2.0f, quantum(-30.f, 30.f, 12));
  EXPECT_NEAR(p->t, 0.5f, quantum(-10.f, 10.f, 12));
  EXPECT_EQ(p->rotor_temperature, 45);
}

// The reply error field as the robot path reads it (ecosystem-conventions.md §1.1, §1.2).
TEST(MitCodec, CubeMarsErrorCodesAreFaultsExceptZero) {
  EXPECT_FALSE(motor_error(MitVariant::kCubeMars, 0).fault);
  const char* want[] = {"over-temperature", "over-current",  "over-voltage",
                        "under-voltage",    "encoder fault", "phase-current unbalance"};
  for (std::uint8_t c = 1; c <= 6; ++c) {
    const MotorError e = motor_error(MitVariant::kCubeMars, c);
    EXPECT_TRUE(e.fault) << int{c};
    ASSERT_NE(e.meaning, nullptr) << int{c};
    EXPECT_STREQ(e.meaning, want[c - 1]);
  }
  // Codes the manual does not define are still faults: the motor says something is wrong.
  for (int c : {7, 0x10, 0xFF}) {
    const MotorError e = motor_error(MitVariant::kCubeMars, static_cast<std::uint8_t>(c));
    EXPECT_TRUE(e.fault) << c;
    EXPECT_EQ(e.meaning, nullptr) << c;
  }
  EXPECT_EQ(motor_error_text(MitVariant::kCubeMars, 2), "CubeMars error code 2 (over-current)");
  EXPECT_EQ(motor_error_text(MitVariant::kCubeMars, 9),
            "CubeMars error code 9 (unknown error code 9)");
}

TEST(MitCodec, DamiaoDisabledAndEnabledAreNotFaults) {
  EXPECT_FALSE(motor_error(MitVariant::kDamiao, 0).fault);
  EXPECT_FALSE(motor_error(MitVariant::kDamiao, 1).fault);
  EXPECT_STREQ(motor_error(MitVariant::kDamiao, 0).meaning, "disabled");
  EXPECT_STREQ(motor_error(MitVariant::kDamiao, 1).meaning, "enabled");
  const char* want[] = {
      "over-voltage",          "under-voltage",      "over-current", "MOS over-temperature",
      "coil over-temperature", "communication lost", "overload"};
  for (std::uint8_t s = 0x8; s <= 0xE; ++s) {
    const MotorError e = motor_error(MitVariant::kDamiao, s);
    EXPECT_TRUE(e.fault) << int{s};
    ASSERT_NE(e.meaning, nullptr) << int{s};
    EXPECT_STREQ(e.meaning, want[s - 0x8]);
  }
  // Undefined status values (2-7, F) are treated as faults: safer than driving on.
  for (int s : {2, 3, 4, 5, 6, 7, 0xF}) {
    const MotorError e = motor_error(MitVariant::kDamiao, static_cast<std::uint8_t>(s));
    EXPECT_TRUE(e.fault) << s;
    EXPECT_EQ(e.meaning, nullptr) << s;
  }
  EXPECT_EQ(motor_error_text(MitVariant::kDamiao, 0xA), "Damiao status 0xA (over-current)");
  EXPECT_EQ(motor_error_text(MitVariant::kDamiao, 0xF), "Damiao status 0xF (unknown status 15)");
  // Through the parser: the status nibble of D0.
  MitReply r;
  r.motor_id = 3;
  r.error = 0xA;
  const auto p =
      parse_reply(encode_reply(0x13, MitVariant::kDamiao, r, {}), MitVariant::kDamiao, {});
  ASSERT_TRUE(p);
  EXPECT_TRUE(motor_error(MitVariant::kDamiao, p->error).fault);
}

TEST(MitCodec, KatzRepliesHaveNoErrorField) {
  for (int c = 0; c <= 0xFF; ++c)
    EXPECT_FALSE(motor_error(MitVariant::kKatz, static_cast<std::uint8_t>(c)).fault) << c;
}
