// The foxglove.websocket.v1 op parser, the server's JSON/binary encoders, the skeleton and
// plottable payloads, the jerk, the bind rule and the hand-over queue.
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <thread>

#include "transports/foxglove/json_writer.hpp"
#include "transports/foxglove/protocol.hpp"
#include "transports/foxglove/sample_queue.hpp"
#include "transports/foxglove/scene.hpp"

namespace fx = anim::foxglove;
using json = nlohmann::json;

TEST(FoxgloveParse, Subscribe) {
  auto r = fx::parse_client_op(
      R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1},{"id":7,"channelId":4294967295}]})");
  ASSERT_TRUE(r.op) << r.error;
  EXPECT_EQ(r.op->kind, fx::ClientOp::Kind::kSubscribe);
  ASSERT_EQ(r.op->subscriptions.size(), 2u);
  EXPECT_EQ(r.op->subscriptions[0].id, 0u);
  EXPECT_EQ(r.op->subscriptions[0].channel_id, 1u);
  EXPECT_EQ(r.op->subscriptions[1].id, 7u);
  EXPECT_EQ(r.op->subscriptions[1].channel_id, 4294967295u);
}

TEST(FoxgloveParse, Unsubscribe) {
  auto r = fx::parse_client_op(R"({"op":"unsubscribe","subscriptionIds":[3,1],"extra":true})");
  ASSERT_TRUE(r.op) << r.error;
  EXPECT_EQ(r.op->kind, fx::ClientOp::Kind::kUnsubscribe);
  EXPECT_EQ(r.op->subscription_ids, (std::vector<uint32_t>{3, 1}));
}

TEST(FoxgloveParse, UnsupportedOpKeepsItsName) {
  auto r = fx::parse_client_op(R"({"op":"getParameters","parameterNames":[]})");
  ASSERT_TRUE(r.op);
  EXPECT_EQ(r.op->kind, fx::ClientOp::Kind::kUnsupported);
  EXPECT_EQ(r.op->name, "getParameters");
}

TEST(FoxgloveParse, ErrorsSayWhatIsWrong) {
  struct Case {
    const char* in;
    const char* says;
  } cases[] = {
      {"", "malformed JSON"},
      {"{\"op\":\"subscribe\"", "malformed JSON"},
      {"[1,2]", "must be a JSON object"},
      {"{\"op\":3}", "\"op\""},
      {"{\"subscriptions\":[]}", "\"op\""},
      {"{\"op\":\"subscribe\"}", "\"subscriptions\" must be an array"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[5]}", "must be an object"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1}]}", "needs \"id\" and \"channelId\""},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":-1,\"channelId\":1}]}", "integers in"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":4294967296,\"channelId\":1}]}",
       "integers in"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1.5,\"channelId\":1}]}", "integers in"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":\"1\",\"channelId\":1}]}", "integers in"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":{}}", "must be an array"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":[null]}", "integers in"},
  };
  for (const auto& c : cases) {
    auto r = fx::parse_client_op(c.in);
    EXPECT_FALSE(r.op) << c.in;
    EXPECT_NE(r.error.find(c.says), std::string::npos) << c.in << " -> " << r.error;
  }
}

TEST(FoxgloveParse, LimitsOnSizeDepthAndCount) {
  fx::ParseLimits lim;
  lim.max_bytes = 100;
  lim.max_items = 2;
  auto big = fx::parse_client_op(std::string(101, ' '), lim);
  ASSERT_FALSE(big.op);
  EXPECT_NE(big.error.find("over the limit of 100"), std::string::npos);
  auto many = fx::parse_client_op(R"({"op":"unsubscribe","subscriptionIds":[1,2,3]})", lim);
  ASSERT_FALSE(many.op);
  EXPECT_NE(many.error.find("more than 2"), std::string::npos);
  // Deep nesting is refused before parsing, brackets inside strings do not count.
  auto deep = fx::parse_client_op(std::string(10000, '[') + std::string(10000, ']'));
  ASSERT_FALSE(deep.op);
  EXPECT_NE(deep.error.find("nested deeper"), std::string::npos);
  auto quoted = fx::parse_client_op(R"({"op":"x","s":"[[[[[[[[[[[[[[[[\"[[[[["})");
  EXPECT_TRUE(quoted.op) << quoted.error;
}

TEST(FoxgloveEncode, ServerInfoAdvertiseStatus) {
  const json info = json::parse(fx::server_info_json("motiond", "42", {{"fps", "30"}}));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "motiond");
  EXPECT_EQ(info["sessionId"], "42");
  EXPECT_TRUE(info["capabilities"].is_array());
  EXPECT_TRUE(info["capabilities"].empty());
  EXPECT_EQ(info["metadata"]["fps"], "30");

  fx::Channel c;
  c.id = 3;
  c.topic = "/motion/jerk";
  c.schema_name = "flowmotion.Jerk";
  c.schema = R"({"type":"object"})";
  const json adv = json::parse(fx::advertise_json({c}));
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 1u);
  EXPECT_EQ(adv["channels"][0]["id"], 3);
  EXPECT_EQ(adv["channels"][0]["topic"], "/motion/jerk");
  EXPECT_EQ(adv["channels"][0]["encoding"], "json");
  EXPECT_EQ(adv["channels"][0]["schemaEncoding"], "jsonschema");
  EXPECT_EQ(adv["channels"][0]["schema"], R"({"type":"object"})");

  // Client text quoted in a status may be invalid UTF-8: replaced, not thrown on.
  const std::string st = fx::status_json(fx::Level::kWarning, "bad \xff op");
  const json s = json::parse(st);
  EXPECT_EQ(s["op"], "status");
  EXPECT_EQ(s["level"], 1);
  EXPECT_NE(s["message"].get<std::string>().find("bad"), std::string::npos);
}

TEST(FoxgloveEncode, MessageDataIsLittleEndian) {
  const std::string m = fx::encode_message_data(0x01020304u, 0x1122334455667788ull, "abc");
  ASSERT_EQ(m.size(), 16u);
  const unsigned char want[13] = {0x01, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77,
                                  0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  EXPECT_EQ(std::memcmp(m.data(), want, 13), 0);
  EXPECT_EQ(m.substr(13), "abc");
}

TEST(FoxgloveEncode, JsonWriterNumbersRoundTripAndEscape) {
  fx::JsonWriter w;
  const float f = 0.1f;
  w.begin_object().field("f", f).field("nan", std::nan("")).field("s", "a\"b\\c\n\x01");
  w.key("a").begin_array().value(1).value(2).end_array().end_object();
  const json j = json::parse(w.str());
  EXPECT_EQ(static_cast<float>(j["f"].get<double>()), f);
  EXPECT_TRUE(j["nan"].is_null());
  EXPECT_EQ(j["s"], "a\"b\\c\n\x01");
  EXPECT_EQ(j["a"], json::array({1, 2}));
}

namespace {

fx::PoseSample sample(uint64_t seq, float x0) {
  fx::PoseSample s;
  s.seq = seq;
  s.t_wall_ns = 1700000000123456789LL;
  s.t_mono_ns = static_cast<int64_t>(seq) * 20000000;
  s.frame = 12.5;
  s.segment_id = 4;
  s.joint_count = 3;
  const float j[9] = {x0, 1.0f, 2.0f, 0.1f, 1.5f, 2.1f, -0.1f, 1.4f, 2.2f};
  std::copy(j, j + 9, s.joints.begin());
  const std::string text = "wave \"right\" hand";
  std::copy(text.begin(), text.end(), s.text.begin());
  s.text_len = static_cast<uint16_t>(text.size());
  return s;
}

}  // namespace

TEST(FoxgloveScene, SkeletonIsASceneUpdateWithJointsBonesAndSeq) {
  const fx::SkeletonInfo sk{{"root", "a", "b"}, {-1, 0, 1}};
  const fx::PoseSample s = sample(17, 0.25f);
  const json j = json::parse(fx::skeleton_scene_json(s, sk, "motion"));
  ASSERT_TRUE(j["deletions"].is_array());
  ASSERT_EQ(j["entities"].size(), 1u);
  const json& e = j["entities"][0];
  EXPECT_EQ(e["id"], "human");
  EXPECT_EQ(e["frame_id"], "motion");
  EXPECT_EQ(e["timestamp"]["sec"], 1700000000);
  EXPECT_EQ(e["timestamp"]["nsec"], 123456789);
  // Every field the foxglove.SceneEntity schema requires is present.
  for (const char* k :
       {"timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
        "spheres", "cylinders", "lines", "triangles", "texts", "models"})
    EXPECT_TRUE(e.contains(k)) << k;
  EXPECT_EQ(e["metadata"][0]["key"], "seq");
  EXPECT_EQ(e["metadata"][0]["value"], "17");
  ASSERT_EQ(e["spheres"].size(), 3u);
  // z-up: (x, y, z)_foxglove = (z, x, y)_model, exactly the float32 values.
  const json& p0 = e["spheres"][0]["pose"]["position"];
  EXPECT_EQ(static_cast<float>(p0["x"].get<double>()), 2.0f);
  EXPECT_EQ(static_cast<float>(p0["y"].get<double>()), 0.25f);
  EXPECT_EQ(static_cast<float>(p0["z"].get<double>()), 1.0f);
  ASSERT_EQ(e["lines"].size(), 1u);
  EXPECT_EQ(e["lines"][0]["type"], 2);
  // Two bones (a<-root, b<-a) = four points, parent first.
  ASSERT_EQ(e["lines"][0]["points"].size(), 4u);
  EXPECT_EQ(static_cast<float>(e["lines"][0]["points"][3]["y"].get<double>()), -0.1f);
  ASSERT_EQ(e["texts"].size(), 1u);
  EXPECT_EQ(e["texts"][0]["text"], "wave \"right\" hand");
}

TEST(FoxgloveScene, JerkIsTheThirdDifferenceAtTheRate) {
  // Joint 0's x follows t^3 / 6 per tick (third difference 1 tick^-3); the rest stay still.
  std::array<fx::PoseSample, 4> s;
  for (int i = 0; i < 4; ++i) s[i] = sample(10 + i, static_cast<float>(i * i * i) / 6.0f);
  const std::array<const fx::PoseSample*, 4> w{&s[0], &s[1], &s[2], &s[3]};
  const auto j = fx::pose_jerk(w, 10.0);
  EXPECT_NEAR(j.max, 1000.0, 1e-3);  // 1 m per tick^3 at 10 Hz = 1000 m/s^3
  EXPECT_EQ(j.max_joint, 0);
  EXPECT_NEAR(j.mean, 1000.0 / 3.0, 1e-3);
  const fx::SkeletonInfo sk{{"root", "a", "b"}, {-1, 0, 1}};
  const json js = json::parse(fx::jerk_json(s[3], j, sk));
  EXPECT_EQ(js["seq"], 13);
  EXPECT_EQ(js["max_joint"], "root");
  EXPECT_NEAR(js["max_jerk"].get<double>(), 1000.0, 1e-3);
}

TEST(FoxgloveScene, TimingAndSafety) {
  fx::PoseSample s = sample(5, 0);
  s.flags = 1u | 4u;  // e-stop, limited
  s.safety_state = "running";
  const json t = json::parse(fx::timing_json(s, 21.5, 20.0, 3.0, 2));
  EXPECT_DOUBLE_EQ(t["jitter_ms"].get<double>(), 1.5);
  EXPECT_EQ(t["viewer_dropped"], 2);
  const json f = json::parse(fx::safety_json(s));
  EXPECT_EQ(f["state"], "running");
  EXPECT_EQ(f["estop"], true);
  EXPECT_EQ(f["limited"], true);
  EXPECT_EQ(f["hold"], false);
  s.safety_state = nullptr;
  EXPECT_EQ(json::parse(fx::safety_json(s))["state"], "no_robot");
}

TEST(FoxgloveQueue, FullQueueDropsNewAndCounts) {
  fx::SampleQueue<int, 4> q;
  for (int i = 0; i < 4; ++i) {
    int* p = q.begin_push();
    ASSERT_NE(p, nullptr);
    *p = i;
    q.commit_push();
  }
  EXPECT_EQ(q.begin_push(), nullptr);
  EXPECT_EQ(q.dropped(), 1u);
  ASSERT_NE(q.front(), nullptr);
  EXPECT_EQ(*q.front(), 0);  // the oldest stays
  q.pop();
  int* p = q.begin_push();
  ASSERT_NE(p, nullptr);
  *p = 9;
  q.commit_push();
  std::vector<int> got;
  while (const int* f = q.front()) {
    got.push_back(*f);
    q.pop();
  }
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3, 9}));
}

TEST(FoxgloveQueue, ProducerAndConsumerThreadsSeeEveryValueInOrder) {
  fx::SampleQueue<uint64_t, 8> q;
  constexpr uint64_t kN = 200000;
  std::thread prod([&] {
    for (uint64_t i = 0; i < kN;) {
      if (uint64_t* p = q.begin_push()) {
        *p = i++;
        q.commit_push();
      }
    }
  });
  uint64_t next = 0;
  while (next < kN) {
    if (const uint64_t* f = q.front()) {
      ASSERT_EQ(*f, next);
      ++next;
      q.pop();
    }
  }
  prod.join();
}
