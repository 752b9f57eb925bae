// The Foxglove WebSocket server over real sockets, with a Boost.Beast client: handshake and
// channel list, subscribe/unsubscribe and message data, bad input (malformed ops, unknown ids,
// huge frames, no subprotocol, too many clients), a client that never reads, and the Viewer
// end to end (pose in, SceneUpdate out).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "transports/foxglove/server.hpp"
#include "transports/foxglove/viewer.hpp"
#include "transports/msgpack/value.hpp"

namespace fx = anim::foxglove;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace http = beast::http;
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

// One plain HTTP request on its own connection; the response (status, headers, body).
http::response<http::string_body> http_request(
    uint16_t port, http::verb method, const std::string& target, std::string body = "",
    std::vector<std::pair<std::string, std::string>> headers = {}) {
  asio::io_context io;
  beast::tcp_stream s(io);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> q(method, target, 11);
  q.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  for (const auto& [k, v] : headers) q.set(k, v);
  q.body() = std::move(body);
  q.prepare_payload();
  http::write(s, q);
  beast::flat_buffer b;
  http::response_parser<http::string_body> parser;
  parser.skip(method == http::verb::head);  // a HEAD answer has Content-Length but no body
  http::read(s, b, parser);
  return parser.release();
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

// The viewer page on the same port: files from the web root, 404/405 for anything else, and a
// clear 503 while the page is not built.
TEST(FoxgloveServer, PlainHttpServesThePageFromTheWebRoot) {
  const auto root =
      std::filesystem::temp_directory_path() / ("anim-web-" + std::to_string(::getpid()));
  std::filesystem::create_directories(root / "assets");
  std::ofstream(root / "index.html") << "<html>page</html>";
  std::ofstream(root / "assets" / "viewer.js") << "console.log(1)";
  std::ofstream(root / "secret.txt") << "no";
  fx::ServerParams p;
  p.web_root = root.string();
  Fixture f(p);
  auto r = http_request(f.srv->port(), http::verb::get, "/");
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r.body(), "<html>page</html>");
  EXPECT_EQ(r[http::field::content_type], "text/html; charset=utf-8");
  r = http_request(f.srv->port(), http::verb::get, "/assets/viewer.js");
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r.body(), "console.log(1)");
  r = http_request(f.srv->port(), http::verb::head, "/assets/viewer.js");
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r[http::field::content_length], "14");
  EXPECT_EQ(r.body(), "");
  EXPECT_EQ(http_request(f.srv->port(), http::verb::get, "/secret.txt").result(),
            http::status::not_found);
  EXPECT_EQ(http_request(f.srv->port(), http::verb::get, "/assets/../secret.txt").result(),
            http::status::not_found);
  EXPECT_EQ(http_request(f.srv->port(), http::verb::get, "/assets/missing.js").result(),
            http::status::not_found);
  EXPECT_EQ(http_request(f.srv->port(), http::verb::put, "/").result(),
            http::status::method_not_allowed);
  // No command handler given: the endpoint does not exist.
  EXPECT_EQ(http_request(f.srv->port(), http::verb::post, "/api/command", "{}",
                         {{"Content-Type", "application/json"}})
                .result(),
            http::status::not_found);
  // The WebSocket side is unchanged on the same port.
  Client c(f.srv->port());
  EXPECT_EQ(c.read_json()["op"], "serverInfo");
  EXPECT_GE(f.srv->stats().http_requests, 8u);
  std::filesystem::remove_all(root);

  fx::ServerParams q;
  q.web_root = "/nonexistent-anim-web";
  q.web_missing = "motiond: page not built (test)";
  Fixture g(q);
  r = http_request(g.srv->port(), http::verb::get, "/");
  EXPECT_EQ(r.result(), http::status::service_unavailable);
  EXPECT_EQ(r.body(), "motiond: page not built (test)\n");
}

// POST /api/command: the JSON body reaches the handler as msgpack and its reply comes back as
// JSON; bad bodies, wrong content types, other origins and oversized bodies are refused with a
// JSON error and never reach the handler.
TEST(FoxgloveServer, CommandEndpointBridgesJsonToTheHandler) {
  std::atomic<int> calls{0};
  fx::ServerParams p;
  p.max_command_bytes = 1024;
  p.command = [&calls](std::string_view req) {
    ++calls;
    auto v = anim::mpk::decode(req);
    const auto* text = v ? v->find("text") : nullptr;
    anim::mpk::Map m{{"v", 1},
                     {"ok", true},
                     {"op", "say"},
                     {"text", text && text->as_string() ? *text->as_string() : "?"}};
    return anim::mpk::encode(anim::mpk::Value(std::move(m)));
  };
  Fixture f(p);
  const std::vector<std::pair<std::string, std::string>> js{{"Content-Type", "application/json"}};
  auto r = http_request(f.srv->port(), http::verb::post, "/api/command",
                        R"({"v":1,"op":"say","text":"wave right hand"})", js);
  EXPECT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r[http::field::content_type], "application/json");
  json j = json::parse(r.body());
  EXPECT_EQ(j["ok"], true);
  EXPECT_EQ(j["text"], "wave right hand");
  EXPECT_EQ(calls.load(), 1);

  r = http_request(f.srv->port(), http::verb::post, "/api/command", "{nope", js);
  EXPECT_EQ(r.result(), http::status::bad_request);
  j = json::parse(r.body());
  EXPECT_EQ(j["ok"], false);
  EXPECT_EQ(j["error"]["code"], "malformed");
  EXPECT_EQ(j["error"]["message"], "malformed JSON");

  r = http_request(f.srv->port(), http::verb::post, "/api/command", "{\"op\":\"stop\"}",
                   {{"Content-Type", "text/plain"}});
  EXPECT_EQ(r.result(), http::status::unsupported_media_type);
  r = http_request(f.srv->port(), http::verb::post, "/api/command", "{\"op\":\"stop\"}",
                   {{"Content-Type", "application/json"}, {"Origin", "http://evil.example"}});
  EXPECT_EQ(r.result(), http::status::forbidden);
  EXPECT_EQ(json::parse(r.body())["error"]["code"], "forbidden");
  r = http_request(f.srv->port(), http::verb::post, "/api/command", "{\"op\":\"stop\"}",
                   {{"Content-Type", "application/json"}, {"Host", "evil.example:8765"}});
  EXPECT_EQ(r.result(), http::status::forbidden);
  r = http_request(f.srv->port(), http::verb::get, "/api/command");
  EXPECT_EQ(r.result(), http::status::method_not_allowed);
  r = http_request(f.srv->port(), http::verb::post, "/api/command",
                   "{\"text\":\"" + std::string(4000, 'a') + "\"}", js);
  EXPECT_EQ(r.result(), http::status::payload_too_large);
  EXPECT_EQ(json::parse(r.body())["error"]["code"], "too_long");
  EXPECT_EQ(calls.load(), 1);
  EXPECT_GE(f.srv->stats().bad_requests, 2u);
  EXPECT_EQ(f.srv->stats().commands, 1u);
  // The server still serves after all that.
  r = http_request(f.srv->port(), http::verb::post, "/api/command",
                   R"({"v":1,"op":"say","text":"bow"})", js);
  EXPECT_EQ(json::parse(r.body())["text"], "bow");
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

TEST(FoxgloveViewer, DrainWakesJustAfterTheNextPoseIsDue) {
  using std::chrono::nanoseconds;
  const int64_t ms = 1000000;
  // 50 Hz: a pose at t = 100 ms, drained at 100.3 ms -> next drain at 121 ms.
  EXPECT_EQ(fx::next_drain_wait(100 * ms, 100 * ms + 300000, 50.0), nanoseconds(20 * ms + 700000));
  // Woken early (another handler ran first): still aims at 121 ms.
  EXPECT_EQ(fx::next_drain_wait(100 * ms, 110 * ms, 50.0), nanoseconds(11 * ms));
  // The pose is late: poll every 1 ms for a few periods, then every 4 ms.
  EXPECT_EQ(fx::next_drain_wait(100 * ms, 125 * ms, 50.0), nanoseconds(1 * ms));
  EXPECT_EQ(fx::next_drain_wait(100 * ms, 200 * ms, 50.0), nanoseconds(4 * ms));
  // No pose yet.
  EXPECT_EQ(fx::next_drain_wait(-1, 5 * ms, 50.0), nanoseconds(4 * ms));
}
