// The Foxglove WebSocket server over real sockets, with a Boost.Beast client: handshake and
// channel list, subscribe/unsubscribe and message data, bad input (malformed ops, unknown ids,
// huge frames, no subprotocol, too many clients), a client that never reads, and the Viewer
// end to end (pose in, SceneUpdate out).
#include <gtest/gtest.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "transports/foxglove/server.hpp"
#include "transports/foxglove/viewer.hpp"

namespace fx = anim::foxglove;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

class Client {
 public:
  explicit Client(uint16_t port, const char* subprotocol = "foxglove.websocket.v1") : ws_(io_) {
    tcp::resolver r(io_);
    asio::connect(ws_.next_layer(), r.resolve("127.0.0.1", std::to_string(port)));
    ws_.set_option(websocket::stream_base::decorator([subprotocol](websocket::request_type& q) {
      if (subprotocol) q.set(beast::http::field::sec_websocket_protocol, subprotocol);
    }));
    ws_.handshake(res_, "127.0.0.1", "/");
  }
  std::string chosen_subprotocol() const {
    return std::string(res_[beast::http::field::sec_websocket_protocol]);
  }
  void send(const std::string& text) {
    ws_.text(true);
    ws_.write(asio::buffer(text));
  }
  // Next message (text or binary); throws on close or error.
  std::string read(bool* binary = nullptr) {
    beast::flat_buffer b;
    ws_.read(b);
    if (binary) *binary = ws_.got_binary();
    return beast::buffers_to_string(b.data());
  }
  json read_json() {
    bool bin = true;
    std::string s = read(&bin);
    EXPECT_FALSE(bin);
    return json::parse(s);
  }
  // Next text message (binary data messages in between are skipped).
  json read_status() {
    for (;;) {
      bool bin = false;
      std::string s = read(&bin);
      if (!bin) return json::parse(s);
    }
  }
  websocket::stream<tcp::socket>& ws() { return ws_; }

 private:
  asio::io_context io_;
  websocket::stream<tcp::socket> ws_;
  websocket::response_type res_;
};

std::vector<fx::Channel> two_channels() {
  std::vector<fx::Channel> c(2);
  c[0].id = 1;
  c[0].topic = "/a";
  c[0].schema_name = "A";
  c[0].schema = "{}";
  c[1].id = 2;
  c[1].topic = "/b";
  c[1].schema_name = "B";
  c[1].schema = "{}";
  return c;
}

struct Fixture {
  std::unique_ptr<fx::Server> srv;
  std::atomic<uint64_t> ticks{0};
  std::atomic<bool> publish{false};
  size_t payload_bytes = 8;
  explicit Fixture(fx::ServerParams p = {}) {
    p.port = 0;
    auto s = fx::Server::create(p, two_channels());
    EXPECT_TRUE(s) << s.message();
    srv = std::move(*s);
    srv->start(
        [this] {
          const uint64_t n = ++ticks;
          if (publish) {
            auto payload = std::make_shared<const std::string>(std::string(payload_bytes, 'x') +
                                                               std::to_string(n));
            srv->publish(1, 1000 + n, payload);
          }
        },
        2ms);
  }
};

}  // namespace

TEST(FoxgloveServer, HandshakeInfoAndChannels) {
  Fixture f;
  Client c(f.srv->port());
  EXPECT_EQ(c.chosen_subprotocol(), "foxglove.websocket.v1");
  const json info = c.read_json();
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "motiond");
  const json adv = c.read_json();
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 2u);
  EXPECT_EQ(adv["channels"][1]["topic"], "/b");
  EXPECT_EQ(f.srv->stats().clients, 1u);
}

TEST(FoxgloveServer, SubscribeGivesMessageDataUnsubscribeStopsIt) {
  Fixture f;
  f.publish = true;
  Client c(f.srv->port());
  c.read_json();
  c.read_json();
  c.send(R"({"op":"subscribe","subscriptions":[{"id":42,"channelId":1}]})");
  bool bin = false;
  const std::string m = c.read(&bin);
  ASSERT_TRUE(bin);
  ASSERT_GT(m.size(), 13u);
  EXPECT_EQ(static_cast<unsigned char>(m[0]), 1);
  uint32_t sub = 0;
  uint64_t ts = 0;
  std::memcpy(&sub, m.data() + 1, 4);  // little-endian host
  std::memcpy(&ts, m.data() + 5, 8);
  EXPECT_EQ(sub, 42u);
  EXPECT_EQ(m.substr(13, 8), "xxxxxxxx");
  EXPECT_EQ(ts, 1000 + std::stoull(m.substr(21)));
  c.send(R"({"op":"unsubscribe","subscriptionIds":[42]})");
  // Then an unknown id: its warning is the next text message, after any data still in flight.
  c.send(R"({"op":"unsubscribe","subscriptionIds":[42]})");
  const json w = c.read_status();
  EXPECT_EQ(w["level"], 1);
  EXPECT_NE(w["message"].get<std::string>().find("unknown subscription id 42"), std::string::npos);
  // Nothing more arrives: the next message is the answer to a later bad op, not data.
  std::this_thread::sleep_for(50ms);
  c.send("{");
  bool b2 = true;
  std::string next;
  do next = c.read(&b2);  // drain data sent before the unsubscribe took effect
  while (b2);
  EXPECT_NE(next.find("malformed JSON"), std::string::npos);
  EXPECT_FALSE(f.srv->has_subscribers(1));
}

TEST(FoxgloveServer, BadOpsGetStatusAndTheConnectionStays) {
  Fixture f;
  Client c(f.srv->port());
  c.read_json();
  c.read_json();
  c.send("not json");
  json s = c.read_json();
  EXPECT_EQ(s["op"], "status");
  EXPECT_EQ(s["level"], 2);
  EXPECT_NE(s["message"].get<std::string>().find("malformed JSON"), std::string::npos);
  c.send(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]})");
  s = c.read_json();
  EXPECT_EQ(s["level"], 1);
  EXPECT_NE(s["message"].get<std::string>().find("unknown channel id 99"), std::string::npos);
  c.send(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1},{"id":1,"channelId":2}]})");
  s = c.read_json();
  EXPECT_NE(s["message"].get<std::string>().find("already in use"), std::string::npos);
  c.send(R"({"op":"advertise","channels":[]})");
  s = c.read_json();
  EXPECT_NE(s["message"].get<std::string>().find("\"advertise\" is not supported"),
            std::string::npos);
  c.ws().binary(true);
  c.ws().write(asio::buffer(std::string("\x01\x00\x00\x00\x00", 5)));
  s = c.read_json();
  EXPECT_NE(s["message"].get<std::string>().find("binary client messages"), std::string::npos);
  EXPECT_TRUE(f.srv->has_subscribers(1));
  EXPECT_FALSE(f.srv->has_subscribers(2));
  EXPECT_GE(f.srv->stats().bad_requests, 5u);
}

TEST(FoxgloveServer, HugeFrameClosesWith1009) {
  fx::ServerParams p;
  p.max_incoming_bytes = 1024;
  Fixture f(p);
  Client c(f.srv->port());
  c.read_json();
  c.read_json();
  c.send(std::string(4096, ' '));
  beast::flat_buffer b;
  beast::error_code ec;
  c.ws().read(b, ec);
  // The close frame arrives with code 1009; the read then ends with `closed`, or with EPIPE
  // when the server's teardown beats our echo of the close frame.
  EXPECT_TRUE(ec) << "read after a huge frame succeeded";
  EXPECT_EQ(c.ws().reason().code, websocket::close_code::too_big) << ec.message();
  // The server goes on: a new client connects.
  Client c2(f.srv->port());
  EXPECT_EQ(c2.read_json()["op"], "serverInfo");
}

TEST(FoxgloveServer, NoSubprotocolOrTooManyClientsIsRefused) {
  fx::ServerParams p;
  p.max_clients = 2;
  Fixture f(p);
  EXPECT_THROW(Client(f.srv->port(), nullptr), beast::system_error);
  EXPECT_THROW(Client(f.srv->port(), "other.protocol"), beast::system_error);
  Client a(f.srv->port());
  Client b(f.srv->port());
  a.read_json();
  b.read_json();
  try {
    Client c(f.srv->port());
    ADD_FAILURE() << "third client accepted";
  } catch (const beast::system_error& e) {
    EXPECT_EQ(e.code(), websocket::error::upgrade_declined) << e.code().message();
  }
  EXPECT_GE(f.srv->stats().refused, 3u);
  // A plain TCP connection that never sends a request does not stop others.
  asio::io_context io;
  tcp::socket idle(io);
  idle.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), f.srv->port()));
  EXPECT_EQ(a.read_json()["op"], "advertise");
}

TEST(FoxgloveServer, AClientThatNeverReadsGetsDropsNotUnboundedQueues) {
  fx::ServerParams p;
  p.max_queued_messages = 8;
  Fixture f(p);
  f.payload_bytes = 256 * 1024;
  Client c(f.srv->port());
  c.send(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})");
  f.publish = true;
  // Never read: the TCP window fills, then the client's queue, then messages are dropped.
  const auto t0 = std::chrono::steady_clock::now();
  while (f.srv->stats().dropped == 0 && std::chrono::steady_clock::now() - t0 < 10s)
    std::this_thread::sleep_for(10ms);
  EXPECT_GT(f.srv->stats().dropped, 0u);
  // The I/O thread was never blocked by it: its timer keeps ticking every 2 ms.
  const uint64_t t1 = f.ticks;
  std::this_thread::sleep_for(200ms);
  EXPECT_GT(f.ticks - t1, 20u);
  // And another client is still served.
  Client d(f.srv->port());
  EXPECT_EQ(d.read_json()["op"], "serverInfo");
}

TEST(FoxgloveViewer, BindRule) {
  EXPECT_TRUE(fx::is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(fx::is_loopback_address("127.1.2.3"));
  EXPECT_TRUE(fx::is_loopback_address("::1"));
  EXPECT_FALSE(fx::is_loopback_address("0.0.0.0"));
  EXPECT_FALSE(fx::is_loopback_address("192.168.1.5"));
  EXPECT_FALSE(fx::is_loopback_address("localhost"));
  fx::ViewerParams p;
  std::string warn;
  EXPECT_TRUE(fx::check_viewer_bind(p, &warn).is_ok());
  EXPECT_TRUE(warn.empty());
  p.host = "0.0.0.0";
  const auto st = fx::check_viewer_bind(p, &warn);
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("allow_remote = true"), std::string::npos);
  p.allow_remote = true;
  EXPECT_TRUE(fx::check_viewer_bind(p, &warn).is_ok());
  EXPECT_NE(warn.find("OPEN TO THE NETWORK"), std::string::npos);
  p.host = "localhost";
  EXPECT_FALSE(fx::check_viewer_bind(p, &warn).is_ok());
}

TEST(FoxgloveViewer, PosesBecomeSceneUpdatesAndPlots) {
  fx::ViewerParams vp;
  vp.enabled = true;
  vp.port = 0;
  fx::Viewer::Providers prov;
  prov.timeline = [] { return std::string(R"({"current_segment_id":3,"segments":[]})"); };
  auto v = fx::Viewer::create(vp, {{"root", "a"}, {-1, 0}}, 50.0, prov);
  ASSERT_TRUE(v) << v.message();
  (*v)->start();
  Client c((*v)->port());
  c.read_json();
  const json adv = c.read_json();
  std::map<std::string, int> ids;
  for (const auto& ch : adv["channels"]) ids[ch["topic"]] = ch["id"];
  ASSERT_TRUE(ids.count("/motion/skeleton"));
  ASSERT_TRUE(ids.count("/motion/jerk"));
  c.send(json{{"op", "subscribe"},
              {"subscriptions",
               {{{"id", 10}, {"channelId", ids["/motion/skeleton"]}},
                {{"id", 11}, {"channelId", ids["/motion/jerk"]}},
                {{"id", 12}, {"channelId", ids["/motion/timeline"]}}}}}
             .dump());
  std::this_thread::sleep_for(50ms);  // the subscription is in before the poses
  for (uint64_t seq = 1; seq <= 6; ++seq) {
    fx::PoseSample* s = (*v)->begin_push();
    ASSERT_NE(s, nullptr);
    s->seq = seq;
    s->t_mono_ns = static_cast<int64_t>(seq) * 20000000;
    s->t_wall_ns = 1700000000000000000LL + s->t_mono_ns;
    s->segment_id = 3;
    s->joint_count = 2;
    s->joints = {};
    s->joints[0] = 0.001f * static_cast<float>(seq * seq * seq);  // constant third difference
    s->joints[4] = 1.0f;
    (*v)->commit();
  }
  int scenes = 0, jerks = 0, timelines = 0;
  uint64_t last_scene_seq = 0;
  while (scenes < 6 || jerks < 3 || timelines < 1) {
    bool bin = false;
    const std::string m = c.read(&bin);
    ASSERT_TRUE(bin);
    uint32_t sub = 0;
    std::memcpy(&sub, m.data() + 1, 4);
    const json j = json::parse(m.substr(13));
    if (sub == 10) {
      ++scenes;
      last_scene_seq = std::stoull(j["entities"][0]["metadata"][0]["value"].get<std::string>());
      EXPECT_EQ(j["entities"][0]["spheres"].size(), 2u);
    } else if (sub == 11) {
      ++jerks;
      // 0.006 m per tick^3 at 50 Hz, on joint 0 only (mean over 2 joints is half).
      EXPECT_NEAR(j["max_jerk"].get<double>(), 0.006 * 125000, 1.0);
      EXPECT_EQ(j["max_joint"], "root");
    } else if (sub == 12) {
      ++timelines;
      EXPECT_EQ(j["current_segment_id"], 3);
    }
  }
  EXPECT_EQ(last_scene_seq, 6u);
  EXPECT_EQ((*v)->stats().queued, 6u);
  EXPECT_EQ((*v)->stats().queue_dropped, 0u);
}
