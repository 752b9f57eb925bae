// The command protocol against the running runtime (fake generator): replies carry the fields
// docs/protocol.md documents, malformed input gets an error reply, and none of it stalls the
// pose stream.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <thread>
#include <zmq_addon.hpp>

#include "runtime/engine/config.hpp"
#include "runtime/engine/runtime.hpp"
#include "runtime/engine/tick_loop.hpp"
#include "runtime/stream/fake_generator.hpp"
#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"

using namespace anim;

namespace {

engine::RuntimeParams test_params() {
  auto p = engine::default_params();
  p.model.fake = true;
  p.pub.endpoint = "tcp://127.0.0.1:*";
  p.stream.idle_text = "respond";
  return p;
}

mpk::Value call(engine::Runtime& rt, mpk::Map m) {
  const std::string rep = rt.handle_request(mpk::encode(mpk::Value(std::move(m))));
  auto v = mpk::decode(
      rep, {.max_bytes = 1 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 16});
  EXPECT_TRUE(v) << v.message();
  return v ? *v : mpk::Value();
}
mpk::Map op(const char* o) {
  mpk::Map m;
  m.emplace_back("v", mpk::Value(1));
  m.emplace_back("op", mpk::Value(o));
  return m;
}
bool ok(const mpk::Value& v) {
  const mpk::Value* o = v.find("ok");
  return o && std::holds_alternative<bool>(o->v) && std::get<bool>(o->v);
}
std::string err_code(const mpk::Value& v) {
  const mpk::Value* e = v.find("error");
  return e && e->find("code") && e->find("code")->as_string() ? *e->find("code")->as_string() : "";
}

}  // namespace

TEST(Runtime, SayReplyHasTheDocumentedFields) {
  auto rt = engine::Runtime::create(test_params());
  ASSERT_TRUE(rt) << rt.message();
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  mpk::Map m = op("say");
  m.emplace_back("text", mpk::Value("walk forward happily"));
  m.emplace_back("seconds", mpk::Value(2.0));
  m.emplace_back("id", mpk::Value(9));
  const auto v = call(**rt, m);
  ASSERT_TRUE(ok(v)) << mpk::to_json(v);
  EXPECT_EQ(v.find("v")->as_double(), 1);
  EXPECT_EQ(*v.find("op")->as_string(), "say");
  EXPECT_EQ(v.find("id")->as_double(), 9);
  EXPECT_TRUE(v.find("segment_id")->is_integer());
  EXPECT_EQ(*v.find("mode")->as_string(), "now");
  EXPECT_EQ(v.find("seconds")->as_double(), 2.0);
  EXPECT_TRUE(v.find("start_frame")->is_integer());
  EXPECT_TRUE(v.find("starts_in_s")->is_number());
  const auto* u = v.find("understood");
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(*u->find("action")->as_string(), "walk");
  ASSERT_NE(u->find("unknown_words")->as_array(), nullptr);

  const auto st = call(**rt, op("status"));
  ASSERT_TRUE(ok(st));
  const auto* s = st.find("status");
  ASSERT_NE(s, nullptr);
  for (const char* k : {"state", "model", "fake", "fps", "rate_hz", "playhead_frame",
                        "committed_end", "lead_frames", "current", "timeline", "generator",
                        "publisher", "stream", "uptime_s", "rss_bytes"})
    EXPECT_NE(s->find(k), nullptr) << k;
  EXPECT_TRUE(std::get<bool>(s->find("fake")->v));
  for (const char* k : {"cycles", "steps", "realtime_factor", "degraded", "lead_target_frames"})
    EXPECT_NE(s->find("generator")->find(k), nullptr) << k;
  for (const char* k : {"published", "underrun_events", "jitter_p99_us"})
    EXPECT_NE(s->find("publisher")->find(k), nullptr) << k;
  // The fake has no jump guard: the counters are there, at zero.
  const auto* jg = s->find("generator")->find("jump_guard");
  ASSERT_NE(jg, nullptr);
  for (const char* k : {"windows", "jump_windows", "left_windows", "jumps_spread", "jumps_left",
                        "max_step_before_m", "flickers_smoothed", "flickers_left"}) {
    ASSERT_NE(jg->find(k), nullptr) << k;
    EXPECT_TRUE(jg->find(k)->is_number()) << k;
    EXPECT_EQ(jg->find(k)->as_double(), 0.0) << k;
  }
  EXPECT_EQ((*rt)->jump_guard_warning(), "");
  (*rt)->deactivate();
}

// motiond logs this when the guard left jumps: the first at once, then at most one a minute,
// each counting what happened since the one before.
TEST(JumpGuardWarning, WarnsAtOnceThenAtMostOncePerInterval) {
  engine::JumpGuardWarning w(60.0);
  stream::StreamStats::JumpGuardTotals t;
  t.windows = 10;
  t.jump_windows = 4;
  t.jumps_spread = 6;
  t.max_step_m = 0.81;
  const int64_t s = 1'000'000'000;
  EXPECT_EQ(w.update(t, 5 * s), "") << "everything spread: nothing to warn about";
  t.windows = 12;
  t.left_windows = 1;
  t.jumps_left = 2;
  const std::string first = w.update(t, 6 * s);
  EXPECT_NE(first.find("left 2 one-frame joint step(s)"), std::string::npos) << first;
  EXPECT_NE(first.find("in 1 of 12 window(s) since the start"), std::string::npos) << first;
  EXPECT_NE(first.find("0.81 m"), std::string::npos) << first;
  t.windows = 20;
  t.left_windows = 3;
  t.jumps_left = 5;
  EXPECT_EQ(w.update(t, 30 * s), "") << "within the interval";
  EXPECT_EQ(w.update(t, 65 * s), "") << "within the interval";
  const std::string second = w.update(t, 66 * s);
  EXPECT_NE(second.find("left 3 one-frame joint step(s)"), std::string::npos) << second;
  EXPECT_NE(second.find("in 2 of 8 window(s) since the last warning 60 s ago"), std::string::npos)
      << second;
  EXPECT_EQ(w.update(t, 200 * s), "") << "nothing new since the last warning";
}

// The status topic: built off the publisher thread (PeriodicBuilder) and sent by the tick, with
// the reply format of the `status` op, at status_period_s, and current (not one stale copy).
TEST(Runtime, StatusTopicCarriesFreshStatusAtItsPeriod) {
  auto p = test_params();
  p.status_period_s = 0.1;
  auto rt = engine::Runtime::create(p);
  ASSERT_TRUE(rt) << rt.message();
  zmq::socket_t sub((*rt)->zmq_context(), zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, p.topics.status);
  sub.set(zmq::sockopt::rcvtimeo, 2000);
  sub.connect((*rt)->stream_endpoint());
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  std::vector<double> published;
  const auto t0 = std::chrono::steady_clock::now();
  while (published.size() < 8) {
    std::vector<zmq::message_t> parts;
    ASSERT_TRUE(zmq::recv_multipart(sub, std::back_inserter(parts))) << "no status message";
    ASSERT_EQ(parts.size(), 2u);
    EXPECT_EQ(parts[0].to_string(), p.topics.status);
    auto v = mpk::decode(
        std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()),
        {.max_bytes = 1 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 16});
    ASSERT_TRUE(v) << v.message();
    ASSERT_TRUE(ok(*v)) << mpk::to_json(*v);
    EXPECT_EQ(*v->find("op")->as_string(), "status");
    const auto* s = v->find("status");
    ASSERT_NE(s, nullptr);
    for (const char* k : {"state", "generator", "publisher", "stream", "sinks", "uptime_s"})
      EXPECT_NE(s->find(k), nullptr) << k;
    published.push_back(s->find("publisher")->find("published")->as_double());
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  (*rt)->deactivate();
  // 8 messages 0.1 s apart (the first may have waited in the socket before the subscription).
  EXPECT_GT(elapsed, 0.45);
  EXPECT_LT(elapsed, 2.0);
  EXPECT_GT(published.back(), published.front()) << "each message is built anew";
  for (size_t k = 1; k < published.size(); ++k) EXPECT_GE(published[k], published[k - 1]);
}

TEST(Runtime, ErrorsAreRepliesAndTheStreamKeepsFlowing) {
  auto rt = engine::Runtime::create(test_params());
  ASSERT_TRUE(rt) << rt.message();
  zmq::socket_t sub((*rt)->zmq_context(), zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "pose");
  sub.set(zmq::sockopt::rcvtimeo, 2000);
  sub.connect((*rt)->stream_endpoint());
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  auto next_seq = [&]() -> uint64_t {
    std::vector<zmq::message_t> parts;
    if (!zmq::recv_multipart(sub, std::back_inserter(parts)) || parts.size() != 2) return 0;
    auto f = mpk::decode_frame(
        std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()));
    return f ? f->seq : 0;
  };
  const uint64_t s0 = next_seq();
  ASSERT_GT(s0, 0u) << "no pose messages";

  mpk::Map unknown = op("say");
  unknown.emplace_back("text", mpk::Value("juggle"));
  auto v = call(**rt, unknown);
  EXPECT_FALSE(ok(v));
  EXPECT_EQ(err_code(v), "unknown_action");
  ASSERT_NE(v.find("error")->find("known_actions"), nullptr);
  EXPECT_FALSE(v.find("error")->find("known_actions")->as_array()->empty());

  mpk::Map longt = op("say");
  longt.emplace_back("text", mpk::Value(std::string(1000, 'w')));
  EXPECT_EQ(err_code(call(**rt, longt)), "too_long");
  EXPECT_EQ(err_code(call(**rt, op("fly"))), "unknown_op");

  // A flood of garbage: each gets a reply, none crashes or stalls publishing.
  std::mt19937 rng(7);
  for (int i = 0; i < 5000; ++i) {
    std::string junk(rng() % 200, '\0');
    for (auto& c : junk) c = static_cast<char>(rng());
    const std::string rep = (*rt)->handle_request(junk);
    auto r = mpk::decode(rep);
    ASSERT_TRUE(r);
    ASSERT_NE(r->find("ok"), nullptr);
  }
  const std::string huge(100000, 'x');
  EXPECT_EQ(err_code(*mpk::decode((*rt)->handle_request(huge))), "too_long");

  // Seq keeps increasing after the flood.
  uint64_t s1 = 0;
  for (int i = 0; i < 50; ++i) s1 = std::max(s1, next_seq());
  EXPECT_GT(s1, s0 + 20);
  const auto st = call(**rt, op("status"));
  EXPECT_EQ(*st.find("status")->find("state")->as_string(), "streaming");

  EXPECT_TRUE(ok(call(**rt, op("shutdown"))));
  EXPECT_TRUE((*rt)->shutdown_requested());
  mpk::Map after = op("say");
  after.emplace_back("text", mpk::Value("walk"));
  EXPECT_EQ(err_code(call(**rt, after)), "shutting_down");
  (*rt)->deactivate();
  EXPECT_TRUE((*rt)->publisher().stats().settled);
}

// motiond feeds the systemd watchdog only while this holds (the tick reads the
// e-stop and drives the robot path).
TEST(Runtime, ReportsWhetherThePublisherThreadTicks) {
  auto rt = engine::Runtime::create(test_params());
  ASSERT_TRUE(rt) << rt.message();
  const int64_t max_age_ns = 200'000'000;
  EXPECT_FALSE((*rt)->publisher_ticking(max_age_ns)) << "not started yet";
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  bool ticked = false;
  for (int i = 0; i < 100 && !ticked; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ticked = (*rt)->publisher_ticking(max_age_ns);
  }
  EXPECT_TRUE(ticked);
  (*rt)->deactivate();
  loop.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE((*rt)->publisher_ticking(max_age_ns)) << "a stopped loop must not look alive";
}

TEST(Runtime, ViewerTakesEveryPoseAndReportsInStatus) {
  auto p = test_params();
  p.viewer.enabled = true;
  p.viewer.port = 0;
  auto rt = engine::Runtime::create(p);
  ASSERT_TRUE(rt) << rt.message();
  EXPECT_EQ((*rt)->viewer_address().rfind("ws://127.0.0.1:", 0), 0u) << (*rt)->viewer_address();
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto st = call(**rt, op("status"));
  const mpk::Value* v = st.find("status")->find("viewer");
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v->find("address")->as_string(), (*rt)->viewer_address());
  const double published = st.find("status")->find("publisher")->find("published")->as_double();
  const double poses = v->find("poses")->as_double();
  EXPECT_GT(poses, 5);
  // The hand-over drains every 4 ms: nothing dropped, every published pose handed over (the
  // status was built a moment after; a pose or two may be in between).
  EXPECT_EQ(v->find("queue_dropped")->as_double(), 0);
  EXPECT_NEAR(poses, published, 2);
  // The port is taken while it runs: a second daemon on it fails with the address.
  p.viewer.port = static_cast<int>(
      std::stoi((*rt)->viewer_address().substr((*rt)->viewer_address().rfind(':') + 1)));
  auto second = engine::Runtime::create(p);
  ASSERT_FALSE(second);
  EXPECT_NE(second.message().find("cannot listen on 127.0.0.1:"), std::string::npos)
      << second.message();
  (*rt)->deactivate();
}

namespace {

struct Received {
  std::string topic;
  mpk::Value v;
};

// Everything the stream publishes for `seconds` (all topics: the empty prefix).
std::vector<Received> receive_all(zmq::socket_t& sub, double seconds) {
  std::vector<Received> out;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    std::vector<zmq::message_t> parts;
    if (!zmq::recv_multipart(sub, std::back_inserter(parts)) || parts.size() != 2) continue;
    auto v = mpk::decode(
        std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()),
        {.max_bytes = 1 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 16});
    if (v) out.push_back({parts[0].to_string(), std::move(*v)});
  }
  return out;
}

bool is_float(const mpk::Value* v) { return v && std::holds_alternative<double>(v->v); }

}  // namespace

// docs/protocol.md "Stream": the meta topic's own name is configurable, so a client that does
// not know the configuration finds `meta.topics` with an all-topics subscription; meta comes
// at meta_period_s (on the first tick at least that long after the previous one); integral
// floats stay floats; pose.frame never decreases and root_pos is joint 0, in the bytes on the
// wire.
TEST(Runtime, RenamedMetaTopicIsFoundWithAnAllTopicsSubscription) {
  auto p = test_params();
  p.topics.meta = "m3ta";
  p.topics.pose = "p0se";
  p.meta_period_s = 0.2;
  p.pub.sndhwm = 10000;  // this test reads everything
  auto rt = engine::Runtime::create(p);
  ASSERT_TRUE(rt) << rt.message();
  zmq::socket_t sub((*rt)->zmq_context(), zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.set(zmq::sockopt::rcvtimeo, 200);
  sub.connect((*rt)->stream_endpoint());
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  const auto got = receive_all(sub, 1.6);
  (*rt)->deactivate();
  std::vector<int64_t> meta_tick_ns;  // the tick that sent a meta: the next pose's t_mono_ns
  bool want_tick = false;
  size_t metas = 0, poses = 0;
  double last_frame = -1;
  for (const auto& m : got) {
    if (m.topic == "m3ta") {
      ++metas;
      EXPECT_EQ(*m.v.find("schema")->as_string(), "flowmotion.stream");
      const auto* t = m.v.find("topics");
      ASSERT_NE(t, nullptr);
      EXPECT_EQ(*t->find("meta")->as_string(), "m3ta");
      EXPECT_EQ(*t->find("pose")->as_string(), "p0se");
      EXPECT_TRUE(is_float(m.v.find("fps"))) << "30.0 is sent as a float";
      EXPECT_TRUE(is_float(m.v.find("rate_hz")));
      want_tick = true;
    } else if (m.topic == "p0se") {
      ++poses;
      const auto* j = m.v.find("joints")->as_array();
      const auto* r = m.v.find("root_pos")->as_array();
      ASSERT_TRUE(j && r && j->size() >= 3 && r->size() == 3);
      for (int k = 0; k < 3; ++k) EXPECT_EQ((*r)[k].as_double(), (*j)[k].as_double());
      ASSERT_TRUE(is_float(m.v.find("frame")));
      const double f = m.v.find("frame")->as_double();
      EXPECT_GE(f, last_frame);
      last_frame = f;
      if (want_tick)
        meta_tick_ns.push_back(static_cast<int64_t>(m.v.find("t_mono_ns")->as_double()));
      want_tick = false;
    }
  }
  EXPECT_GT(poses, 40u);
  ASSERT_GE(metas, 5u);
  ASSERT_GE(meta_tick_ns.size(), 5u);
  for (size_t k = 1; k < meta_tick_ns.size(); ++k) {
    const double dt = (meta_tick_ns[k] - meta_tick_ns[k - 1]) / 1e9;
    EXPECT_GE(dt, 0.2 - 1e-6);
    EXPECT_LT(dt, 0.2 + 0.25) << "one tick late, plus slack for a loaded host";
  }
}

// docs/protocol.md "Error codes" and "Validation order", the part after the codec: every error
// echoes `op` and `id`, and a request with several faults gets the first in the documented
// order. max_text_chars counts characters (code points), not bytes.
TEST(Runtime, CommandErrorsEchoOpAndIdAndComeInTheDocumentedOrder) {
  auto p = test_params();
  p.stream.max_text_chars = 10;
  p.stream.max_upcoming_segments = 4;
  auto rt = engine::Runtime::create(p);
  ASSERT_TRUE(rt) << rt.message();
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  auto say = [&](const std::string& text, std::optional<mpk::Value> seconds,
                 const char* o = "say") {
    mpk::Map m = op(o);
    m.emplace_back("text", mpk::Value(text));
    if (seconds) m.emplace_back("seconds", *seconds);
    m.emplace_back("id", mpk::Value("tag"));
    return call(**rt, m);
  };
  auto check = [&](const mpk::Value& v, const char* code, const char* o) {
    EXPECT_EQ(err_code(v), code) << mpk::to_json(v);
    ASSERT_NE(v.find("op"), nullptr) << code;
    EXPECT_EQ(*v.find("op")->as_string(), o);
    ASSERT_NE(v.find("id"), nullptr) << code;
    EXPECT_EQ(*v.find("id")->as_string(), "tag");
  };
  // empty_text before too_long / bad_seconds / unknown_action; then too_long, bad_seconds,
  // unknown_action in that order.
  check(say("  \t ", mpk::Value(-1.0)), "empty_text", "say");
  check(say("juggle juggle juggle", mpk::Value(-1.0)), "too_long", "say");
  check(say("juggle", mpk::Value(-1.0), "queue"), "bad_seconds", "queue");
  check(say("juggle", std::nullopt), "unknown_action", "say");
  // Ten characters in fifteen bytes are within a limit of ten; eleven are not.
  EXPECT_TRUE(ok(say("walk \xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9", std::nullopt)));
  const auto eleven = say("walk \xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9", std::nullopt);
  check(eleven, "too_long", "say");
  EXPECT_NE(mpk::to_json(eleven).find("11 characters"), std::string::npos) << mpk::to_json(eleven);
  // An integral `seconds` may come as an int; the reply's is a float.
  const auto two = say("walk", mpk::Value(2), "queue");
  ASSERT_TRUE(ok(two)) << mpk::to_json(two);
  EXPECT_TRUE(is_float(two.find("seconds")));
  EXPECT_TRUE(is_float(two.find("starts_in_s")));
  EXPECT_EQ(*two.find("mode")->as_string(), "queue");
  // queue_full comes last: after the text checks.
  for (int i = 0; i < 8; ++i) (void)say("wave", mpk::Value(1.0), "queue");
  check(say("wave", mpk::Value(1.0), "queue"), "queue_full", "queue");
  check(say("juggle", mpk::Value(1.0), "queue"), "unknown_action", "queue");
  // shutting_down comes before the text checks; status is still answered.
  mpk::Map sd = op("shutdown");
  ASSERT_TRUE(ok(call(**rt, sd)));
  check(say("", std::nullopt), "shutting_down", "say");
  EXPECT_TRUE(ok(call(**rt, op("status"))));
  (*rt)->deactivate();
}

// docs/protocol.md "Segments": ids are unique and never 0; the automatic idle after a bounded
// segment carries a fresh id and the idle text; `stop` carries its reply's id and the idle
// text; a bounded segment spans seconds x fps frames; a queue after it starts where it ends,
// as its reply said relative to the say's; poses carry the nearest frame's segment.
TEST(Runtime, SegmentIdsAndTextsOfSaidIdleAndStopSegments) {
  auto p = test_params();
  p.pub.sndhwm = 10000;
  auto rt = engine::Runtime::create(p);
  ASSERT_TRUE(rt) << rt.message();
  zmq::socket_t sub((*rt)->zmq_context(), zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.set(zmq::sockopt::rcvtimeo, 200);
  sub.connect((*rt)->stream_endpoint());
  ASSERT_TRUE((*rt)->activate());
  engine::TickLoop loop(**rt);  // motiond's loop: Runtime::update every period
  loop.start();
  std::vector<Received> got = receive_all(sub, 0.6);
  auto text_req = [&](const char* o, const char* text, double seconds) {
    mpk::Map m = op(o);
    m.emplace_back("text", mpk::Value(text));
    m.emplace_back("seconds", mpk::Value(seconds));
    return call(**rt, m);
  };
  const auto a = text_req("say", "walk", 1.0);
  const auto b = text_req("queue", "wave", 0.5);
  ASSERT_TRUE(ok(a) && ok(b));
  auto more = receive_all(sub, 2.5);  // both played, then the automatic idle
  got.insert(got.end(), more.begin(), more.end());
  const auto st = call(**rt, op("stop"));
  ASSERT_TRUE(ok(st));
  more = receive_all(sub, 0.8);
  got.insert(got.end(), more.begin(), more.end());
  (*rt)->deactivate();
  auto id_of = [](const mpk::Value& v) {
    return static_cast<uint64_t>(v.find("segment_id")->as_double());
  };
  const uint64_t ida = id_of(a), idb = id_of(b), ids = id_of(st);
  EXPECT_EQ(b.find("start_frame")->as_double() - a.find("start_frame")->as_double(), 30);
  std::map<int64_t, std::pair<uint64_t, std::string>> frames;  // index -> segment, text
  for (const auto& m : got)
    if (m.topic == p.topics.frame)
      frames[static_cast<int64_t>(m.v.find("index")->as_double())] = {
          id_of(m.v), *m.v.find("text")->as_string()};
  ASSERT_GT(frames.size(), 60u);
  std::map<uint64_t, std::string> text_of;
  std::map<uint64_t, int64_t> first, count;
  std::vector<uint64_t> order;
  for (const auto& [f, st2] : frames) {
    EXPECT_NE(st2.first, 0u);
    if (!first.count(st2.first)) {
      first[st2.first] = f;
      order.push_back(st2.first);
      text_of[st2.first] = st2.second;
    }
    EXPECT_EQ(text_of[st2.first], st2.second) << "one text per segment";
    ++count[st2.first];
  }
  // idle (start), walk, wave, automatic idle, stop's idle: each id once, in one run of frames.
  ASSERT_EQ(order.size(), 5u);
  EXPECT_EQ(text_of[order[0]], "respond");
  EXPECT_EQ(order[1], ida);
  EXPECT_EQ(order[2], idb);
  EXPECT_EQ(order[4], ids);
  const uint64_t auto_idle = order[3];
  EXPECT_NE(auto_idle, ida);
  EXPECT_NE(auto_idle, idb);
  EXPECT_NE(auto_idle, ids);
  EXPECT_EQ(text_of[auto_idle], "respond");
  EXPECT_EQ(text_of[ids], "respond");
  EXPECT_EQ(text_of[ida], "walk");
  EXPECT_EQ(count[ida], 30);
  EXPECT_EQ(count[idb], 15);
  EXPECT_EQ(first[idb], first[ida] + 30);
  // The say's estimate: at or a little after the reply's start_frame (the generator thread
  // picks the command up a moment later); the queue's is off by exactly as much.
  const int64_t late = first[ida] - static_cast<int64_t>(a.find("start_frame")->as_double());
  EXPECT_GE(late, 0);
  EXPECT_LE(late, 3);
  EXPECT_EQ(first[idb] - static_cast<int64_t>(b.find("start_frame")->as_double()), late);
  // Poses: the segment of the nearest model frame.
  size_t checked = 0;
  for (const auto& m : got) {
    if (m.topic != p.topics.pose) continue;
    const auto it =
        frames.find(static_cast<int64_t>(std::floor(m.v.find("frame")->as_double() + 0.5)));
    if (it == frames.end()) continue;
    EXPECT_EQ(id_of(m.v), it->second.first);
    ++checked;
  }
  EXPECT_GT(checked, 100u);
}

TEST(Runtime, RejectsAnIdleActionTheModelDoesNotKnow) {
  auto p = test_params();
  p.stream.idle_text = "levitate";
  auto rt = engine::Runtime::create(p);
  ASSERT_FALSE(rt);
  EXPECT_NE(rt.message().find("idle_text"), std::string::npos);
}

// A model of T = 50 diffusion steps (issue #19 item 3): a stream asking for more steps per
// window is refused at start and on reload, naming both numbers.
namespace {
class FiftyStepGenerator final : public stream::WindowGenerator {
 public:
  int feature_dim() const override { return g_->feature_dim(); }
  double fps() const override { return g_->fps(); }
  const stream::SkeletonInfo& skeleton() const override { return g_->skeleton(); }
  std::string describe() const override { return g_->describe(); }
  bool is_fake() const override { return true; }
  Result<stream::Understanding> understand(const std::string& t) override {
    return g_->understand(t);
  }
  std::vector<std::string> known_actions() const override { return g_->known_actions(); }
  Status generate(const stream::WindowRequest& r, stream::WindowResult& o) override {
    return g_->generate(r, o);
  }
  int max_steps() const override { return 50; }

 private:
  std::unique_ptr<stream::WindowGenerator> g_ = stream::make_fake_generator();
};
}  // namespace

TEST(Runtime, RefusesMoreStepsPerWindowThanTheModelHas) {
  auto p = test_params();
  p.stream.steps = 60;
  auto rt = engine::Runtime::create(p, std::make_unique<FiftyStepGenerator>());
  ASSERT_FALSE(rt);
  EXPECT_NE(rt.message().find("[stream] steps 60 exceeds the model's diffusion_steps 50"),
            std::string::npos)
      << rt.message();
  p.stream.steps = 50;
  p.stream.min_steps = std::min(p.stream.min_steps, 50);
  auto fine = engine::Runtime::create(p, std::make_unique<FiftyStepGenerator>());
  ASSERT_TRUE(fine) << fine.message();
  auto more = p;
  more.stream.steps = 51;
  auto r = (*fine)->reload(more);
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("reload refused"), std::string::npos) << r.message();
}

TEST(Config, ShippedConfigParsesAndErrorsNameTheLine) {
  auto p = engine::load_config(std::string(ANIM_SOURCE_DIR) + "/config/motiond.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(p->command.endpoint, "tcp://127.0.0.1:5560");
  EXPECT_EQ(p->pub.endpoint.rfind("tcp://127.0.0.1:", 0), 0u);
  EXPECT_DOUBLE_EQ(p->publish.rate_hz, 50.0);

  auto bad = engine::parse_config("[stream]\nsteps = 10\nhorizon_frames = \"sixty\"\n", "x.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("x.toml:3"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("horizon_frames"), std::string::npos);
  auto typo = engine::parse_config("[publish]\n\nrate = 50\n", "y.toml");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.message().find("y.toml:3"), std::string::npos) << typo.message();
  EXPECT_NE(typo.message().find("rate"), std::string::npos);
  auto range = engine::parse_config("[publish]\nrate_hz = 0\n", "z.toml");
  ASSERT_FALSE(range);
  EXPECT_NE(range.message().find("z.toml:2"), std::string::npos) << range.message();
  // TOML spells NaN and infinity; NaN would pass every range check and reach the publisher.
  for (const char* text : {"[publish]\nrate_hz = nan\n", "[model]\nguidance = inf\n",
                           "[publish]\nstatus_period_s = -nan\n"}) {
    auto nonfinite = engine::parse_config(text, "n.toml");
    ASSERT_FALSE(nonfinite) << text;
    EXPECT_NE(nonfinite.message().find("finite"), std::string::npos) << nonfinite.message();
  }
  // 4294967356 is 60 after narrowing to 32 bits; it must be refused, not read as 60.
  auto wide = engine::parse_config("[stream]\nhorizon_frames = 4294967356\n", "o.toml");
  ASSERT_FALSE(wide);
  EXPECT_NE(wide.message().find("4294967356"), std::string::npos) << wide.message();
  for (const char* text : {"[zmq]\nmax_message_bytes = 0\n", "[stream]\nmax_segment_s = -1\n",
                           "[publish]\nsoft_frames = -2\n", "[stream]\ncontext_frames = 0\n"}) {
    auto unbounded = engine::parse_config(text, "u.toml");
    ASSERT_FALSE(unbounded) << text;
    EXPECT_NE(unbounded.message().find("out of range"), std::string::npos) << unbounded.message();
  }
  auto no_ctx = engine::parse_config("[stream]\ninterrupt_context_frames = 0\n", "c.toml");
  ASSERT_FALSE(no_ctx);
  EXPECT_NE(no_ctx.message().find("interrupt_context_frames"), std::string::npos);
  auto syntax = engine::parse_config("[stream\n", "w.toml");
  ASSERT_FALSE(syntax);
  EXPECT_NE(syntax.message().find("w.toml:1"), std::string::npos) << syntax.message();
}

TEST(Config, ViewerIsOffLoopbackAndRefusesRemoteUnlessAllowed) {
  auto shipped = engine::load_config(std::string(ANIM_SOURCE_DIR) + "/config/motiond.toml");
  ASSERT_TRUE(shipped) << shipped.message();
  EXPECT_FALSE(shipped->viewer.enabled);
  EXPECT_EQ(shipped->viewer.host, "127.0.0.1");
  EXPECT_EQ(shipped->viewer.port, 8765);
  EXPECT_FALSE(shipped->viewer.allow_remote);
  auto on = engine::parse_config("[viewer]\nenabled = true\nport = 9001\n", "v.toml");
  ASSERT_TRUE(on) << on.message();
  EXPECT_TRUE(on->viewer.enabled);
  EXPECT_EQ(on->viewer.port, 9001);
  auto remote = engine::parse_config("[viewer]\nenabled = true\nhost = \"0.0.0.0\"\n", "r.toml");
  ASSERT_FALSE(remote);
  EXPECT_NE(remote.message().find("allow_remote = true"), std::string::npos) << remote.message();
  auto allowed = engine::parse_config(
      "[viewer]\nenabled = true\nhost = \"0.0.0.0\"\nallow_remote = true\n", "a.toml");
  EXPECT_TRUE(allowed) << allowed.message();
  auto name = engine::parse_config("[viewer]\nenabled = true\nhost = \"localhost\"\n", "n.toml");
  ASSERT_FALSE(name);
  EXPECT_NE(name.message().find("numeric"), std::string::npos) << name.message();
  auto port = engine::parse_config("[viewer]\nport = 70000\n", "p.toml");
  ASSERT_FALSE(port);
  EXPECT_NE(port.message().find("out of range"), std::string::npos) << port.message();
}

TEST(Config, InterruptCycleKeys) {
  auto p = engine::parse_config(
      "[stream]\ninterrupt_horizon_frames = 20\ninterrupt_steps = 2\ninterrupt_guidance = 1.0\n",
      "i.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(p->stream.interrupt_horizon_frames, 20);
  EXPECT_EQ(p->stream.interrupt_steps, 2);
  EXPECT_DOUBLE_EQ(p->stream.interrupt_guidance, 1.0);
  auto bad = engine::parse_config("[stream]\n\ninterrupt_steps = 0\n", "j.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("interrupt_steps"), std::string::npos) << bad.message();
}

TEST(Config, HostKeys) {
  auto shipped = engine::load_config(std::string(ANIM_SOURCE_DIR) + "/config/motiond.toml");
  ASSERT_TRUE(shipped) << shipped.message();
  // The shipped file documents the defaults: both must agree.
  const auto d = engine::default_params();
  EXPECT_EQ(shipped->host.blas_threads, d.host.blas_threads);
  EXPECT_EQ(shipped->host.cpu_latency_us, d.host.cpu_latency_us);
  EXPECT_EQ(shipped->host.lock_memory, d.host.lock_memory);
  auto p = engine::parse_config(
      "[host]\nblas_threads = 0\ncpu_latency_us = -1\nlock_memory = false\n", "h.toml");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(p->host.blas_threads, 0);
  EXPECT_EQ(p->host.cpu_latency_us, -1);
  EXPECT_FALSE(p->host.lock_memory);
  auto bad = engine::parse_config("[host]\n\ncpu_latency_us = -5\n", "k.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("k.toml:3"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("cpu_latency_us"), std::string::npos);
}

// Whatever the machine allows, each requested setting is either in effect or explained in a
// warning, and nothing is fatal (no GPIO-style hard failure for a tuning knob).
TEST(HostTuning, EachSettingIsAppliedOrExplained) {
  engine::HostParams h;
  h.blas_threads = 1;
  h.cpu_latency_us = 0;
  h.lock_memory = true;
  const auto r = engine::apply_host_tuning(h);
  if (r.blas_threads_before >= 0) {
    EXPECT_EQ(r.blas_threads, 1) << r.summary();
  }
  EXPECT_NE(r.cpu_latency_held, r.warnings.find("cpu_latency_us") != std::string::npos)
      << r.warnings;
  EXPECT_NE(r.memory_locked, r.warnings.find("lock_memory") != std::string::npos) << r.warnings;
  EXPECT_NE(r.summary().find("cpu latency request"), std::string::npos);
  engine::release_host_tuning();
  engine::HostParams off;
  off.blas_threads = 0;
  off.cpu_latency_us = -1;
  off.lock_memory = false;
  const auto r2 = engine::apply_host_tuning(off);
  EXPECT_FALSE(r2.cpu_latency_held);
  EXPECT_FALSE(r2.memory_locked);
  EXPECT_TRUE(r2.warnings.empty()) << r2.warnings;
}
