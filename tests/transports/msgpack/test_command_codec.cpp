// Command wire format (docs/protocol.md "Commands"): good requests, every documented error
// code, and garbage that must be rejected without crashing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"

using namespace anim::mpk;

namespace {
std::string req(Map m) { return encode(Value(std::move(m))); }
Map base(const char* op) {
  Map m;
  m.emplace_back("v", Value(1));
  m.emplace_back("op", Value(op));
  return m;
}
std::string code_of(const std::string& bytes) {
  auto r = parse_request(bytes);
  return r.error ? r.error->code : "";
}
}  // namespace

TEST(CommandCodec, ParsesSayWithAllFields) {
  Map m = base("say");
  m.emplace_back("text", Value("walk forward"));
  m.emplace_back("seconds", Value(2.5));
  m.emplace_back("mode", Value("queue"));
  m.emplace_back("id", Value(42));
  m.emplace_back("future_key", Value(true));
  auto r = parse_request(req(m));
  ASSERT_TRUE(r.request) << r.error->message;
  EXPECT_EQ(r.request->op, Op::kSay);
  EXPECT_EQ(r.request->text, "walk forward");
  EXPECT_DOUBLE_EQ(*r.request->seconds, 2.5);
  EXPECT_TRUE(r.request->queue);
  EXPECT_EQ(r.request->id.as_double(), 42);
  ASSERT_EQ(r.request->ignored_keys.size(), 1u);
  EXPECT_EQ(r.request->ignored_keys[0], "future_key");
}

TEST(CommandCodec, IntegerSecondsAndQueueOpAndDefaults) {
  Map m = base("queue");
  m.emplace_back("text", Value("bow"));
  m.emplace_back("seconds", Value(3));
  auto r = parse_request(req(m));
  ASSERT_TRUE(r.request);
  EXPECT_TRUE(r.request->queue);
  EXPECT_DOUBLE_EQ(*r.request->seconds, 3.0);
  Map s = base("say");
  s.emplace_back("text", Value("bow"));
  r = parse_request(req(s));
  ASSERT_TRUE(r.request);
  EXPECT_FALSE(r.request->queue);
  EXPECT_FALSE(r.request->seconds.has_value());
  for (const char* op : {"stop", "status", "shutdown"})
    EXPECT_TRUE(parse_request(req(base(op))).request) << op;
}

TEST(CommandCodec, EveryErrorCode) {
  EXPECT_EQ(code_of(""), "malformed");
  EXPECT_EQ(code_of("\xc1"), "malformed");                          // reserved byte
  EXPECT_EQ(code_of(encode(Value(Array{Value(1)}))), "malformed");  // not a map
  EXPECT_EQ(code_of(req(base("say")) + "x"), "malformed");          // trailing bytes
  Map nov;
  nov.emplace_back("op", Value("status"));
  EXPECT_EQ(code_of(req(nov)), "missing_field");
  Map v2 = base("status");
  v2[0].second = Value(2);
  EXPECT_EQ(code_of(req(v2)), "bad_version");
  Map vs = base("status");
  vs[0].second = Value("1");
  EXPECT_EQ(code_of(req(vs)), "bad_version");
  EXPECT_EQ(code_of(req(base("dance"))), "unknown_op");
  Map opint;
  opint.emplace_back("v", Value(1));
  opint.emplace_back("op", Value(7));
  EXPECT_EQ(code_of(req(opint)), "wrong_type");
  EXPECT_EQ(code_of(req(base("say"))), "missing_field");  // no text
  Map tx = base("say");
  tx.emplace_back("text", Value(5));
  EXPECT_EQ(code_of(req(tx)), "wrong_type");
  Map sec = base("say");
  sec.emplace_back("text", Value("walk"));
  sec.emplace_back("seconds", Value("long"));
  EXPECT_EQ(code_of(req(sec)), "wrong_type");
  Map mode = base("say");
  mode.emplace_back("text", Value("walk"));
  mode.emplace_back("mode", Value("later"));
  EXPECT_EQ(code_of(req(mode)), "bad_mode");
  Map big = base("say");
  big.emplace_back("text", Value(std::string(70000, 'x')));
  EXPECT_EQ(code_of(req(big)), "too_long");
  // Deep nesting is refused, not recursed into.
  Value deep(Array{});
  for (int i = 0; i < 100; ++i) deep = Value(Array{deep});
  Map d = base("status");
  d.emplace_back("x", deep);
  EXPECT_EQ(code_of(req(d)), "malformed");
}

TEST(CommandCodec, IdIsEchoedInErrors) {
  Map m = base("nope");
  m.emplace_back("id", Value("abc"));
  auto r = parse_request(req(m));
  ASSERT_TRUE(r.error);
  const std::string rep = encode_error_reply(*r.error);
  auto v = decode(rep);
  ASSERT_TRUE(v);
  EXPECT_EQ(*v->find("id")->as_string(), "abc");
  EXPECT_EQ(std::get<bool>(v->find("ok")->v), false);
  EXPECT_EQ(*v->find("error")->find("code")->as_string(), "unknown_op");
  EXPECT_EQ(v->find("v")->as_double(), 1);
}

TEST(CommandCodec, RandomBytesNeverCrash) {
  std::mt19937 rng(1234);
  const std::string good = req(base("status"));
  for (int i = 0; i < 20000; ++i) {
    std::string s;
    if (i % 2 == 0) {
      s.resize(rng() % 64);
      for (auto& c : s) c = static_cast<char>(rng());
    } else {
      s = good;  // mutate a valid request
      for (int k = 0; k < 3; ++k) s[rng() % s.size()] = static_cast<char>(rng());
    }
    auto r = parse_request(s);
    EXPECT_TRUE(r.request.has_value() != r.error.has_value());
  }
}

TEST(FrameCodec, PoseRoundTrip) {
  FrameEncoder e;
  float root[3] = {1, 2, 3}, quat[4] = {0, 0.5f, 0, 0.8660254f}, joints[6] = {1, 2, 3, 4, 5, 6};
  PoseView p;
  p.seq = 7;
  p.t_mono_ns = 123;
  p.t_wall_ns = 456;
  p.frame = 10.5;
  p.segment_id = 3;
  p.text = "walk";
  p.root_pos = root;
  p.root_quat = quat;
  p.joints = joints;
  p.joint_count = 2;
  auto d = decode_frame(e.pose(p));
  ASSERT_TRUE(d) << d.message();
  EXPECT_EQ(d->seq, 7u);
  EXPECT_EQ(d->t_mono_ns, 123);
  EXPECT_DOUBLE_EQ(d->frame, 10.5);
  EXPECT_EQ(d->text, "walk");
  ASSERT_EQ(d->joints.size(), 6u);
  EXPECT_EQ(d->joints[5], 6.f);
  EXPECT_EQ(d->root_quat[3], 0.8660254f);
  auto raw = decode(e.pose(p));
  ASSERT_TRUE(raw);
  // Integral floats stay floats on the wire (typed clients rely on it).
  EXPECT_TRUE(std::holds_alternative<double>(raw->find("joints")->as_array()->at(0).v));
  p.frame = 3.0;
  auto raw3 = decode(e.pose(p));
  ASSERT_TRUE(raw3);
  EXPECT_TRUE(std::holds_alternative<double>(raw3->find("frame")->v));
  EXPECT_EQ(static_cast<unsigned char>(encode(Value(2.0))[0]), 0xcb);
  for (const char* k : {"v", "seq", "t_mono_ns", "t_wall_ns", "frame", "segment_id", "text",
                        "holding", "root_pos", "root_quat", "joints"})
    EXPECT_NE(raw->find(k), nullptr) << k;
}

// A frame from another encoder may carry counters as floats, including NaN and values no
// integer holds; casting those is undefined, so they are saturated instead.
TEST(FrameCodec, SaturatesCountersThatAreNotIntegers) {
  Map m;
  m.emplace_back("v", Value(1));
  m.emplace_back("seq", Value(1e300));
  m.emplace_back("index", Value(-1e300));
  m.emplace_back("t_mono_ns", Value(std::nan("")));
  m.emplace_back("segment_id", Value(-1.0));
  m.emplace_back("frame", Value(2.5));
  auto d = decode_frame(encode(Value(std::move(m))));
  ASSERT_TRUE(d) << d.message();
  EXPECT_EQ(d->seq, UINT64_MAX);
  EXPECT_EQ(d->index, INT64_MIN);
  EXPECT_EQ(d->t_mono_ns, 0);
  EXPECT_EQ(d->segment_id, 0u);
  Map n;
  n.emplace_back("v", Value(1));
  n.emplace_back("seq", Value(static_cast<uint64_t>(UINT64_MAX - 1)));  // exact, not via double
  n.emplace_back("frame", Value(std::nan("")));
  auto e = decode_frame(encode(Value(std::move(n))));
  ASSERT_TRUE(e) << e.message();
  EXPECT_EQ(e->seq, UINT64_MAX - 1);
  EXPECT_EQ(e->index, 0);  // no index: the rounded frame, and NaN rounds to 0
}

namespace {
Value reply_of(const std::string& bytes) {
  auto r = parse_request(bytes);
  EXPECT_TRUE(r.error);
  auto v = decode(r.error ? encode_error_reply(*r.error) : std::string());
  EXPECT_TRUE(v);
  return v ? *v : Value();
}
}  // namespace

// docs/protocol.md "Error codes": decoding errors echo neither `op` nor `id`; once the request is
// a map its `id` is echoed; once `op` is one of the five it is echoed too.
TEST(CommandCodec, ErrorsEchoIdOnceAMapAndOpOnceKnown) {
  auto with_id = [](Map m) {
    m.emplace_back("id", Value("c1"));
    return req(std::move(m));
  };
  struct Case {
    std::string bytes;
    const char* code;
    bool id, op;
  };
  Map nov;
  nov.emplace_back("op", Value("say"));
  Map v2 = base("say");
  v2[0].second = Value(2);
  Map noop;
  noop.emplace_back("v", Value(1));
  Map opint = noop;
  opint.emplace_back("op", Value(7));
  Map notext = base("queue");
  Map textint = base("say");
  textint.emplace_back("text", Value(5));
  Map badsec = base("say");
  badsec.emplace_back("text", Value("walk"));
  badsec.emplace_back("seconds", Value(true));
  Map badmode = base("queue");
  badmode.emplace_back("text", Value("walk"));
  badmode.emplace_back("mode", Value("later"));
  const std::vector<Case> cases = {
      {"\xc1", "malformed", false, false},
      {with_id(base("say")) + "x", "malformed", false, false},  // trailing bytes: not decoded
      {encode(Value(Array{Value(1)})), "malformed", false, false},
      {with_id(nov), "missing_field", true, false},
      {with_id(v2), "bad_version", true, false},
      {with_id(noop), "missing_field", true, false},
      {with_id(opint), "wrong_type", true, false},
      {with_id(base("dance")), "unknown_op", true, false},
      {with_id(notext), "missing_field", true, true},
      {with_id(textint), "wrong_type", true, true},
      {with_id(badsec), "wrong_type", true, true},
      {with_id(badmode), "bad_mode", true, true},
  };
  for (const auto& c : cases) {
    const Value v = reply_of(c.bytes);
    ASSERT_TRUE(v.find("error")) << c.code;
    EXPECT_EQ(*v.find("error")->find("code")->as_string(), c.code);
    EXPECT_EQ(v.find("id") != nullptr, c.id) << c.code;
    if (c.id) {
      EXPECT_EQ(*v.find("id")->as_string(), "c1");
    }
    EXPECT_EQ(v.find("op") != nullptr, c.op) << c.code;
  }
  EXPECT_EQ(*reply_of(with_id(badmode)).find("op")->as_string(), "queue");
  // A nil id is the same as none.
  Map nil_id = base("dance");
  nil_id.emplace_back("id", Value());
  EXPECT_EQ(reply_of(req(nil_id)).find("id"), nullptr);
}

// docs/protocol.md "Validation order": with several faults the first in the documented order
// is reported.
TEST(CommandCodec, SeveralFaultsReportTheFirstInTheDocumentedOrder) {
  Map m;  // everything wrong: no v, op not a string, text a number, mode bad
  m.emplace_back("op", Value(3));
  m.emplace_back("text", Value(1));
  m.emplace_back("mode", Value("later"));
  EXPECT_EQ(code_of(req(m)), "missing_field");  // v first
  m.emplace_back("v", Value(2));
  EXPECT_EQ(code_of(req(m)), "bad_version");  // then its value
  m.back().second = Value(1);
  EXPECT_EQ(code_of(req(m)), "wrong_type");  // then op
  m[0].second = Value("fly");
  EXPECT_EQ(code_of(req(m)), "unknown_op");
  m[0].second = Value("say");
  auto r = parse_request(req(m));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->code, "wrong_type");  // then text, before mode
  EXPECT_NE(r.error->message.find("text"), std::string::npos);
  m[1].second = Value("walk");
  m.emplace_back("seconds", Value("x"));
  r = parse_request(req(m));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->code, "wrong_type");  // seconds before mode
  EXPECT_NE(r.error->message.find("seconds"), std::string::npos);
  m.back().second = Value(-1.0);  // out of range is the runtime's check, after the codec's
  EXPECT_EQ(code_of(req(m)), "bad_mode");
  // A request too large for the decoder is too_long whatever it holds.
  EXPECT_EQ(code_of(std::string(70 * 1024, '\xc1')), "too_long");
}

// docs/protocol.md "Request keys": how `mode` on a `queue`, a bool `seconds`, a float `v` and
// keys of other ops are classified.
TEST(CommandCodec, ModeOnQueueBoolSecondsAndKeysOfOtherOps) {
  Map q = base("queue");
  q.emplace_back("text", Value("bow"));
  q.emplace_back("mode", Value("now"));
  auto r = parse_request(req(q));
  ASSERT_TRUE(r.request);
  EXPECT_TRUE(r.request->queue) << "the op decides: a queue op always queues";
  EXPECT_TRUE(r.request->ignored_keys.empty());
  q.back().second = Value(1);
  EXPECT_EQ(code_of(req(q)), "wrong_type") << "mode is still checked on queue";
  q.back().second = Value();
  r = parse_request(req(q));
  ASSERT_TRUE(r.request);  // nil = absent
  EXPECT_TRUE(r.request->queue);

  Map s = base("say");
  s.emplace_back("text", Value("bow"));
  s.emplace_back("seconds", Value(true));
  EXPECT_EQ(code_of(req(s)), "wrong_type");
  s.back().second = Value(false);
  EXPECT_EQ(code_of(req(s)), "wrong_type");
  s.back().second = Value(static_cast<uint64_t>(2));
  r = parse_request(req(s));
  ASSERT_TRUE(r.request);
  EXPECT_EQ(*r.request->seconds, 2.0);

  Map vf = base("status");
  vf[0].second = Value(1.0);
  EXPECT_EQ(code_of(req(vf)), "bad_version") << "v must be an int";

  Map stop = base("stop");
  stop.emplace_back("text", Value(42));  // not read, so not checked
  stop.emplace_back("mode", Value("later"));
  stop.emplace_back("colour", Value("red"));
  r = parse_request(req(stop));
  ASSERT_TRUE(r.request);
  EXPECT_EQ(r.request->ignored_keys, (std::vector<std::string>{"text", "mode", "colour"}));
}
