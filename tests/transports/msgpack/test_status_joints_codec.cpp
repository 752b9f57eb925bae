// The status and joints codecs (transports/msgpack): the bytes are exactly those of an
// independent encoder written from docs/protocol.md (the fuzz seeds, written by
// tests/fuzz/make_status_joints_seeds.py; like msgpack-c's pack_float it writes integral joint
// values as ints, as the daemon's joints message always did), decoding gives every field back,
// optional parts appear only when set, and the decoders name what is wrong.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "transports/msgpack/joints_codec.hpp"
#include "transports/msgpack/status_codec.hpp"
#include "transports/msgpack/value.hpp"

namespace anim::mpk {
namespace {

std::string seed(const char* name) {
  std::ifstream in(std::string(ANIM_SOURCE_DIR) + "/tests/fuzz/status_joints_seeds/" + name,
                   std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> keys(const Value& v) {
  std::vector<std::string> k;
  for (const auto& [name, x] : *v.as_map()) k.push_back(name);
  return k;
}

// The message of tests/fuzz/status_joints_seeds/joints.msgpack.
const std::vector<float> kPos{0.1f, -0.2f, 1.5f}, kVel{0.f, 2.f, -1.f};
const float kRootPos[3] = {0.f, 0.f, 0.8f}, kRootQuat[4] = {0.f, 0.f, 0.f, 1.f};

JointsView seed_joints() {
  JointsView j;
  j.seq = 42;
  j.t_mono_ns = 123456789012;
  j.t_wall_ns = 1700000000000000000;
  j.state = "running";
  j.motors_enabled = true;
  j.flags = 4;
  j.position = kPos;
  j.velocity = kVel;
  j.root_pos = kRootPos;
  j.root_quat = kRootQuat;
  return j;
}

TEST(JointsCodec, BytesAreTheDocumentedMessage) {
  msgpack::sbuffer b(joints_message_capacity(3));
  encode_joints(seed_joints(), b);
  const std::string want = seed("joints.msgpack");
  ASSERT_FALSE(want.empty());
  EXPECT_EQ(std::string(b.data(), b.size()), want);
  auto v = decode(want);
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(keys(*v),
            (std::vector<std::string>{"v", "seq", "t_mono_ns", "t_wall_ns", "state",
                                      "motors_enabled", "flags", "position", "velocity", "root"}));
}

TEST(JointsCodec, DecodeGivesEveryFieldBack) {
  msgpack::sbuffer b;
  encode_joints(seed_joints(), b);
  auto d = decode_joints({b.data(), b.size()});
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_EQ(d->seq, 42u);
  EXPECT_EQ(d->t_mono_ns, 123456789012);
  EXPECT_EQ(d->t_wall_ns, 1700000000000000000);
  EXPECT_EQ(d->state, "running");
  EXPECT_TRUE(d->motors_enabled);
  EXPECT_EQ(d->flags, 4u);
  EXPECT_EQ(d->position, kPos);
  EXPECT_EQ(d->velocity, kVel);
  EXPECT_EQ(d->root, (std::vector<float>{0.f, 0.f, 0.8f, 0.f, 0.f, 0.f, 1.f}));
}

TEST(JointsCodec, ReusedBufferKeepsOnlyTheLastMessage) {
  msgpack::sbuffer b;
  JointsView j = seed_joints();
  encode_joints(j, b);
  const size_t first = b.size();
  j.seq = 43;
  encode_joints(j, b);
  EXPECT_EQ(b.size(), first);
  EXPECT_EQ(decode_joints({b.data(), b.size()})->seq, 43u);
}

TEST(JointsCodec, DecodeNamesWhatIsWrong) {
  EXPECT_NE(decode_joints("\x91\x01").status().message().find("not a map"), std::string::npos);
  Map m;
  m.emplace_back("v", Value(1));
  auto r = decode_joints(encode(Value(m)));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("\"seq\" missing"), std::string::npos)
      << r.status().message();
  m.emplace_back("seq", Value(-1));
  r = decode_joints(encode(Value(m)));
  EXPECT_NE(r.status().message().find("\"seq\" out of range"), std::string::npos)
      << r.status().message();
}

StatusMessage seed_status() {
  StatusMessage s;
  s.state = "streaming";
  s.model = "flowmdm default";
  s.fps = 30.0;
  s.rate_hz = 50.0;
  s.playhead_frame = 120.5;
  s.committed_end = 150;
  s.lead_frames = 29.5;
  s.plan_end = 300;
  s.plan_lead_frames = 179.5;
  s.current_segment_id = 3;
  s.current_text = "walk forward";
  s.timeline = {{3, "walk forward", 90, 210, false}, {4, "", 210, std::nullopt, true}};
  auto& g = s.generator;
  g = {12,
       80.0,
       75.0,
       120.0,
       "normal",
       196,
       20,
       1,
       60.0,
       60.0,
       20,
       45,
       13.9,
       false,
       "",
       0,
       "",
       0.001,
       {12, 1, 0, 2, 0, 0.05, 1, 0}};
  s.publisher = {500, 300, 0, 0, false, 1, 0, 50.0, 900.0, 2000.0, 800.0, 100.0, false, "EPERM"};
  s.stream = {"tcp://127.0.0.1:5556", 1500, 0};
  Map robot;
  robot.emplace_back("robot", Value("g1"));
  robot.emplace_back("safety_state", Value("running"));
  robot.emplace_back("motors_enabled", Value(true));
  robot.emplace_back("frames", Value(uint64_t{500}));
  s.robot = Value(std::move(robot));
  s.viewer = ViewerStatus{"ws://127.0.0.1:8765", 1, 1, 0, 500, 0, 0, 2000, 0, "", false, 0, 0};
  s.security = SecurityStatus{2, 3, 7, 5, 1, 1, 1, 1, 3, 9, 4, 3, 1, 1, 7};
  s.sinks = {{"can", 500, 0, 0, true}};
  s.uptime_s = 10.5;
  s.rss_bytes = 205000000;
  return s;
}

TEST(StatusCodec, BytesAreTheDocumentedMessage) {
  const std::string want = seed("status.msgpack");
  ASSERT_FALSE(want.empty());
  EXPECT_EQ(encode(encode_status(seed_status())), want);
}

TEST(StatusCodec, KeysInWireOrder) {
  const Value v = encode_status(seed_status());
  EXPECT_EQ(keys(v),
            (std::vector<std::string>{
                "state",          "model",         "fake",        "fps",       "rate_hz",
                "playhead_frame", "committed_end", "lead_frames", "plan_end",  "plan_lead_frames",
                "current",        "timeline",      "generator",   "publisher", "stream",
                "robot",          "viewer",        "security",    "sinks",     "uptime_s",
                "rss_bytes"}));
  EXPECT_EQ(keys(*v.find("publisher")).back(), "realtime_error");
  EXPECT_TRUE(v.find("timeline")->as_array()->at(1).find("end_frame")->is_nil());
  // Integers stay integers and counters unsigned, as clients read them.
  EXPECT_TRUE(std::holds_alternative<int64_t>(v.find("committed_end")->v));
  EXPECT_TRUE(std::holds_alternative<uint64_t>(v.find("rss_bytes")->v));
  EXPECT_TRUE(std::holds_alternative<double>(v.find("fps")->v));
  EXPECT_TRUE(std::holds_alternative<int64_t>(v.find("generator")->find("steps")->v));
}

TEST(StatusCodec, OptionalPartsOnlyWhenSet) {
  StatusMessage s = seed_status();
  s.robot.reset();
  s.viewer.reset();
  s.security.reset();
  s.publisher.realtime_error.clear();
  const Value v = encode_status(s);
  EXPECT_EQ(v.find("robot"), nullptr);
  EXPECT_EQ(v.find("viewer"), nullptr);
  EXPECT_EQ(v.find("security"), nullptr);
  EXPECT_EQ(v.find("publisher")->find("realtime_error"), nullptr);
  auto d = decode_status(v);
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_FALSE(d->robot.has_value());
  EXPECT_FALSE(d->viewer.has_value());
  EXPECT_FALSE(d->security.has_value());
}

TEST(StatusCodec, DecodeGivesTheSameMessageBack) {
  const std::string bytes = encode(encode_status(seed_status()));
  auto v = decode(bytes);
  ASSERT_TRUE(v.ok());
  auto d = decode_status(*v);
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_EQ(d->timeline.size(), 2u);
  EXPECT_EQ(d->timeline[0].end_frame, 210);
  EXPECT_FALSE(d->timeline[1].end_frame.has_value());
  EXPECT_EQ(d->generator.jump_guard.jumps_spread, 2u);
  EXPECT_EQ(d->publisher.realtime_error, "EPERM");
  ASSERT_TRUE(d->viewer.has_value());
  EXPECT_EQ(d->viewer->messages_sent, 2000u);
  ASSERT_TRUE(d->security.has_value());
  EXPECT_EQ(d->security->refused_unknown_key, 5u);
  EXPECT_EQ(d->security->allowlist_reload_errors, 1u);
  EXPECT_EQ(d->security->handshake_failed, 9u);
  EXPECT_EQ(d->security->handshake_failed_crypto, 3u);
  EXPECT_EQ(d->security->handshake_failed_auth, 7u);
  EXPECT_EQ(d->sinks.at(0).name, "can");
  EXPECT_EQ(encode(encode_status(*d)), bytes);
}

TEST(StatusCodec, DecodeNamesWhatIsWrong) {
  Value v = encode_status(seed_status());
  auto& m = std::get<Map>(v.v);
  for (auto& [k, x] : m)
    if (k == "generator")
      for (auto& [gk, gx] : std::get<Map>(x.v))
        if (gk == "jump_guard") gx = Value("no");
  auto r = decode_status(v);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("\"generator.jump_guard\" is not a map"), std::string::npos)
      << r.status().message();
  EXPECT_NE(decode_status(Value(1)).status().message().find("not a map"), std::string::npos);
}

}  // namespace
}  // namespace anim::mpk
