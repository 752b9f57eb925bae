#include "transports/foxglove/server.hpp"

#include <algorithm>
#include <array>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include "transports/foxglove/http_api.hpp"

namespace anim::foxglove {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

// True when a Sec-WebSocket-Protocol list (comma separated tokens) offers `want`.
bool offers(std::string_view list, std::string_view want) {
  while (!list.empty()) {
    const size_t comma = list.find(',');
    std::string_view tok = list.substr(0, comma);
    while (!tok.empty() && (tok.front() == ' ' || tok.front() == '\t')) tok.remove_prefix(1);
    while (!tok.empty() && (tok.back() == ' ' || tok.back() == '\t')) tok.remove_suffix(1);
    if (tok == want) return true;
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  return false;
}

struct Counters {
  std::atomic<uint64_t> clients{0}, connections{0}, refused{0}, messages_sent{0}, bytes_sent{0},
      dropped{0}, bad_requests{0}, http_requests{0}, commands{0};
};

// A page file, whole (the bundle is a few hundred KB; at most 32 MiB is read). nullopt when
// it cannot be read.
std::optional<std::string> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return std::nullopt;
  f.seekg(0, std::ios::end);
  const std::streamoff n = f.tellg();
  if (n < 0 || n > (32 << 20)) return std::nullopt;
  std::string s(static_cast<size_t>(n), '\0');
  f.seekg(0);
  if (!f.read(s.data(), n)) return std::nullopt;
  return s;
}

}  // namespace

class Session;

struct Server::Impl {
  ServerParams p;
  std::vector<Channel> channels;
  std::map<uint32_t, size_t> channel_index;  // id -> index in channels
  std::vector<int> subscribers;              // per channel index; I/O thread only
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::steady_timer timer{io};
  std::function<std::chrono::nanoseconds()> on_timer;  // returns the wait until its next call
  std::thread th;
  std::set<std::shared_ptr<Session>> sessions;  // upgraded clients; I/O thread only
  size_t pending = 0;                           // connections still in the handshake
  std::string server_info, advertise;
  std::string address;  // fixed after bind, so any thread may read them
  uint16_t port = 0;
  Counters c;
  bool started = false;

  void do_accept();
  void arm_timer(std::chrono::nanoseconds wait);
};

// One client. Lives while an async operation holds a shared_ptr to it (and in `sessions`
// while upgraded).
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(Server::Impl& s, tcp::socket sock) : srv_(s), ws_(std::move(sock)) {}

  void run() {
    ++srv_.pending;
    parser_.body_limit(srv_.p.max_command_bytes);
    beast::get_lowest_layer(ws_).expires_after(srv_.p.handshake_timeout);
    http::async_read(
        beast::get_lowest_layer(ws_), hbuf_, parser_,
        [self = shared_from_this()](beast::error_code ec, size_t) { self->on_http(ec); });
  }

  void send_text(std::string text) {
    Out o;
    o.text = true;
    o.payload = std::make_shared<const std::string>(std::move(text));
    enqueue(std::move(o));
  }

  // Message data to every subscription of this client on the channel.
  void send_data(uint32_t channel_id, uint64_t ts,
                 const std::shared_ptr<const std::string>& payload) {
    for (const auto& [sub, ch] : subs_) {
      if (ch != channel_id) continue;
      Out o;
      encode_message_header(sub, ts, o.header);
      o.payload = payload;
      enqueue(std::move(o));
    }
  }

  void close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).close();
  }

 private:
  struct Out {
    bool text = false;
    unsigned char header[kMessageHeaderBytes] = {};
    std::shared_ptr<const std::string> payload;
    size_t size() const { return payload->size() + (text ? 0 : kMessageHeaderBytes); }
  };

  void refuse(http::status st, std::string why) {
    srv_.c.refused.fetch_add(1, std::memory_order_relaxed);
    respond(st, "text/plain", std::move(why) + "\n");
  }

  // One response, then the connection closes (one request per connection keeps the session
  // simple; the page makes few requests).
  void respond(http::status st, std::string_view content_type, std::string body,
               bool head_only = false) {
    auto res = std::make_shared<http::response<http::string_body>>(st, parser_.get().version());
    res->set(http::field::server, "motiond");
    res->set(http::field::content_type,
             beast::string_view(content_type.data(), content_type.size()));
    res->set(http::field::cache_control, "no-cache");
    res->set("X-Content-Type-Options", "nosniff");
    res->keep_alive(false);
    res->body() = std::move(body);
    res->prepare_payload();
    if (head_only) res->body().clear();  // Content-Length stays that of the GET
    http::async_write(beast::get_lowest_layer(ws_), *res,
                      [self = shared_from_this(), res](beast::error_code, size_t) {
                        beast::error_code ec;
                        beast::get_lowest_layer(self->ws_).socket().shutdown(
                            tcp::socket::shutdown_send, ec);
                      });
  }

  // A request that is not a WebSocket upgrade: the page, its assets, or a command.
  void plain_http(const http::request<http::string_body>& req) {
    srv_.c.http_requests.fetch_add(1, std::memory_order_relaxed);
    const std::string_view target(req.target().data(), req.target().size());
    const std::string_view path = target.substr(0, target.find('?'));
    if (path == "/api/command") {
      if (req.method() != http::verb::post) {
        auto res = http::status::method_not_allowed;
        return respond(res, "application/json",
                       error_reply_json("malformed", "use POST with a JSON command body"));
      }
      return command(req);
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return respond(http::status::method_not_allowed, "text/plain",
                     "motiond: only GET (page), POST /api/command and WebSocket upgrades "
                     "(foxglove.websocket.v1) are served here\n");
    const bool head = req.method() == http::verb::head;
    const auto asset = resolve_asset(target);
    if (!asset)
      return respond(http::status::not_found, "text/plain",
                     "motiond: no such page (the viewer is at /; Foxglove connects with a "
                     "WebSocket to this address)\n",
                     head);
    std::optional<std::string> body;
    if (!srv_.p.web_root.empty()) body = read_file(srv_.p.web_root + "/" + asset->path);
    if (!body) {
      if (asset->path == "index.html")
        return respond(http::status::service_unavailable, "text/plain", srv_.p.web_missing + "\n",
                       head);
      return respond(http::status::not_found, "text/plain", "motiond: no such asset\n", head);
    }
    respond(http::status::ok, asset->content_type, std::move(*body), head);
  }

  void command(const http::request<http::string_body>& req) {
    auto fail = [&](http::status st, std::string_view code, std::string_view msg) {
      srv_.c.bad_requests.fetch_add(1, std::memory_order_relaxed);
      respond(st, "application/json", error_reply_json(code, msg));
    };
    if (!srv_.p.command) return fail(http::status::not_found, "unknown_op", "no command handler");
    const auto host = req[http::field::host];
    const auto origin = req[http::field::origin];
    if (const std::string why =
            check_command_headers(std::string_view(host.data(), host.size()),
                                  std::string_view(origin.data(), origin.size()));
        !why.empty())
      return fail(http::status::forbidden, "forbidden", why);
    // A JSON content type makes a cross-site fetch preflight (which is not answered), so
    // another page cannot post a "simple" form or text request here.
    const auto ct = req[http::field::content_type];
    if (std::string_view(ct.data(), ct.size()).substr(0, 16) != "application/json")
      return fail(http::status::unsupported_media_type, "malformed",
                  "Content-Type must be application/json");
    const JsonCommand jc = json_command_to_msgpack(req.body(), srv_.p.max_command_bytes);
    if (!jc.ok()) {
      return fail(
          jc.code == "too_long" ? http::status::payload_too_large : http::status::bad_request,
          jc.code, jc.message);
    }
    srv_.c.commands.fetch_add(1, std::memory_order_relaxed);
    std::string reply;
    try {
      reply = srv_.p.command(jc.msgpack);
    } catch (const std::exception& e) {
      return fail(http::status::internal_server_error, "internal", e.what());
    }
    respond(http::status::ok, "application/json", msgpack_reply_to_json(reply));
  }

  void on_http(beast::error_code ec) {
    --srv_.pending;
    if (ec == http::error::body_limit) {
      srv_.c.http_requests.fetch_add(1, std::memory_order_relaxed);
      srv_.c.bad_requests.fetch_add(1, std::memory_order_relaxed);
      return respond(
          http::status::payload_too_large, "application/json",
          error_reply_json("too_long", "request body over the limit of " +
                                           std::to_string(srv_.p.max_command_bytes) + " bytes"));
    }
    if (ec) return;  // timeout, reset, or not HTTP: just closes
    const auto& req = parser_.get();
    if (!websocket::is_upgrade(req)) return plain_http(req);
    const auto offered = req[http::field::sec_websocket_protocol];
    if (!offers(std::string_view(offered.data(), offered.size()), kSubprotocol))
      return refuse(
          http::status::bad_request,
          "motiond: the client must offer the WebSocket subprotocol " + std::string(kSubprotocol));
    if (srv_.sessions.size() >= srv_.p.max_clients)
      return refuse(
          http::status::service_unavailable,
          "motiond: too many viewer clients (limit " + std::to_string(srv_.p.max_clients) + ")");
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout t =
        websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.handshake_timeout = srv_.p.handshake_timeout;
    ws_.set_option(t);  // idle clients are pinged; a dead one is closed
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::server, "motiond");
      res.set(http::field::sec_websocket_protocol, std::string(kSubprotocol));
    }));
    ws_.read_message_max(srv_.p.max_incoming_bytes);
    ws_.auto_fragment(false);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code e) { self->on_accept(e); });
  }

  void on_accept(beast::error_code ec) {
    if (ec) return;
    beast::error_code ignore;
    beast::get_lowest_layer(ws_).socket().set_option(tcp::no_delay(true), ignore);
    srv_.sessions.insert(shared_from_this());
    srv_.c.clients.store(srv_.sessions.size(), std::memory_order_relaxed);
    srv_.c.connections.fetch_add(1, std::memory_order_relaxed);
    send_text(srv_.server_info);
    send_text(srv_.advertise);
    do_read();
  }

  void do_read() {
    rbuf_.clear();
    ws_.async_read(
        rbuf_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) return finish();  // closed, reset, or over read_message_max (Beast sent 1009)
    if (ws_.got_binary()) {
      bad("binary client messages are not supported (the server has no clientPublish "
          "capability)");
    } else {
      const auto d = rbuf_.cdata();
      handle(std::string_view(static_cast<const char*>(d.data()), d.size()));
    }
    do_read();
  }

  void bad(const std::string& msg, Level level = Level::kError) {
    srv_.c.bad_requests.fetch_add(1, std::memory_order_relaxed);
    send_text(status_json(level, msg));
  }

  void handle(std::string_view text) {
    ParseLimits lim;
    lim.max_bytes = srv_.p.max_incoming_bytes;
    lim.max_items = srv_.p.max_subscriptions;
    auto r = parse_client_op(text, lim);
    if (!r.op) return bad(r.error);
    const ClientOp& op = *r.op;
    switch (op.kind) {
      case ClientOp::Kind::kSubscribe:
        for (const Subscription& s : op.subscriptions) {
          const auto ch = srv_.channel_index.find(s.channel_id);
          if (ch == srv_.channel_index.end()) {
            bad("subscribe: unknown channel id " + std::to_string(s.channel_id), Level::kWarning);
          } else if (subs_.count(s.id)) {
            bad("subscribe: subscription id " + std::to_string(s.id) + " is already in use");
          } else if (subs_.size() >= srv_.p.max_subscriptions) {
            bad("subscribe: more than " + std::to_string(srv_.p.max_subscriptions) +
                " subscriptions");
          } else {
            subs_.emplace(s.id, s.channel_id);
            ++srv_.subscribers[ch->second];
          }
        }
        return;
      case ClientOp::Kind::kUnsubscribe:
        for (uint32_t id : op.subscription_ids) {
          const auto it = subs_.find(id);
          if (it == subs_.end()) {
            bad("unsubscribe: unknown subscription id " + std::to_string(id), Level::kWarning);
            continue;
          }
          --srv_.subscribers[srv_.channel_index.at(it->second)];
          subs_.erase(it);
        }
        return;
      case ClientOp::Kind::kUnsupported:
        return bad("op \"" + op.name + "\" is not supported by this server");
    }
  }

  void enqueue(Out o) {
    if (closed_) return;
    if (queue_.size() >= srv_.p.max_queued_messages ||
        queued_bytes_ + o.size() > srv_.p.max_queued_bytes) {
      srv_.c.dropped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    queued_bytes_ += o.size();
    queue_.push_back(std::move(o));
    if (!writing_) do_write();
  }

  void do_write() {
    writing_ = true;
    const Out& o = queue_.front();
    ws_.text(o.text);
    auto done = [self = shared_from_this()](beast::error_code ec, size_t n) {
      self->on_write(ec, n);
    };
    if (o.text) {
      ws_.async_write(asio::buffer(*o.payload), std::move(done));
    } else {
      const std::array<asio::const_buffer, 2> bufs{asio::buffer(o.header, kMessageHeaderBytes),
                                                   asio::buffer(*o.payload)};
      ws_.async_write(bufs, std::move(done));
    }
  }

  void on_write(beast::error_code ec, size_t n) {
    writing_ = false;
    if (ec) {
      close();  // the pending read fails and finish() cleans up
      return;
    }
    srv_.c.messages_sent.fetch_add(1, std::memory_order_relaxed);
    srv_.c.bytes_sent.fetch_add(n, std::memory_order_relaxed);
    queued_bytes_ -= queue_.front().size();
    queue_.pop_front();
    if (!queue_.empty() && !closed_) do_write();
  }

  void finish() {
    if (closed_) return;
    closed_ = true;
    for (const auto& [sub, ch] : subs_) --srv_.subscribers[srv_.channel_index.at(ch)];
    subs_.clear();
    srv_.sessions.erase(shared_from_this());
    srv_.c.clients.store(srv_.sessions.size(), std::memory_order_relaxed);
  }

  Server::Impl& srv_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer hbuf_;
  http::request_parser<http::string_body> parser_;
  beast::flat_buffer rbuf_;
  std::map<uint32_t, uint32_t> subs_;  // subscription id -> channel id
  std::deque<Out> queue_;
  size_t queued_bytes_ = 0;
  bool writing_ = false, closed_ = false;
};

void Server::Impl::do_accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket sock) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) {
      // Half-open handshakes are bounded too: past twice the client limit they are dropped.
      if (pending >= 2 * p.max_clients + 2) {
        c.refused.fetch_add(1, std::memory_order_relaxed);
        beast::error_code ignore;
        sock.close(ignore);
      } else {
        std::make_shared<Session>(*this, std::move(sock))->run();
      }
    }
    do_accept();
  });
}

void Server::Impl::arm_timer(std::chrono::nanoseconds wait) {
  timer.expires_after(std::max(wait, std::chrono::nanoseconds(100000)));
  timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    arm_timer(on_timer ? on_timer() : std::chrono::nanoseconds(std::chrono::milliseconds(10)));
  });
}

Result<std::unique_ptr<Server>> Server::create(ServerParams p, std::vector<Channel> channels) {
  std::unique_ptr<Server> s(new Server());
  s->impl_ = std::make_unique<Impl>();
  Impl& m = *s->impl_;
  m.p = std::move(p);
  m.channels = std::move(channels);
  m.subscribers.assign(m.channels.size(), 0);
  for (size_t i = 0; i < m.channels.size(); ++i) {
    if (!m.channel_index.emplace(m.channels[i].id, i).second)
      return error(Errc::kInvalidArgument,
                   "foxglove: duplicate channel id " + std::to_string(m.channels[i].id));
  }
  const std::string where = m.p.host + ":" + std::to_string(m.p.port);
  beast::error_code ec;
  const auto addr = asio::ip::make_address(m.p.host, ec);
  if (ec) return error(Errc::kInvalidArgument, "viewer: bad address \"" + m.p.host + "\"");
  const tcp::endpoint ep(addr, m.p.port);
  m.acceptor.open(ep.protocol(), ec);
  if (!ec) m.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(ep, ec);
  if (!ec) m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    return error(Errc::kUnavailable, "viewer: cannot listen on " + where + ": " + ec.message());
  const auto bound = m.acceptor.local_endpoint(ec);
  m.port = ec ? m.p.port : bound.port();
  m.address = "ws://" + (ep.address().is_v6() ? "[" + m.p.host + "]" : m.p.host) + ":" +
              std::to_string(m.port);
  m.server_info = server_info_json(m.p.name, std::to_string(::time(nullptr)), m.p.metadata);
  m.advertise = advertise_json(m.channels);
  return s;
}

Server::~Server() { stop(); }

void Server::start(std::function<void()> on_timer, std::chrono::milliseconds period) {
  start([f = std::move(on_timer), period]() -> std::chrono::nanoseconds {
    if (f) f();
    return period;
  });
}

void Server::start(std::function<std::chrono::nanoseconds()> on_timer) {
  Impl& m = *impl_;
  if (m.started) return;
  m.started = true;
  m.on_timer = std::move(on_timer);
  m.do_accept();
  m.arm_timer(std::chrono::nanoseconds(0));
  m.th = std::thread([&m] {
    for (;;) {
      try {
        m.io.run();
        return;
      } catch (const std::exception&) {
        // A handler threw (allocation failure): keep serving.
      }
    }
  });
}

void Server::stop() {
  if (!impl_) return;
  Impl& m = *impl_;
  if (m.th.joinable()) {
    asio::post(m.io, [&m] {
      beast::error_code ec;
      m.acceptor.close(ec);
      m.timer.cancel();
      for (const auto& s :
           std::vector<std::shared_ptr<Session>>(m.sessions.begin(), m.sessions.end()))
        s->close();
      m.io.stop();
    });
    m.th.join();
  }
  m.sessions.clear();
}

uint16_t Server::port() const { return impl_->port; }

std::string Server::address() const { return impl_->address; }

bool Server::has_subscribers(uint32_t channel_id) const {
  const auto it = impl_->channel_index.find(channel_id);
  return it != impl_->channel_index.end() && impl_->subscribers[it->second] > 0;
}

void Server::publish(uint32_t channel_id, uint64_t timestamp_ns,
                     const std::shared_ptr<const std::string>& payload) {
  if (!has_subscribers(channel_id)) return;
  for (const auto& s : impl_->sessions) s->send_data(channel_id, timestamp_ns, payload);
}

ServerStats Server::stats() const {
  const Counters& c = impl_->c;
  ServerStats s;
  s.clients = c.clients.load(std::memory_order_relaxed);
  s.connections = c.connections.load(std::memory_order_relaxed);
  s.refused = c.refused.load(std::memory_order_relaxed);
  s.messages_sent = c.messages_sent.load(std::memory_order_relaxed);
  s.bytes_sent = c.bytes_sent.load(std::memory_order_relaxed);
  s.dropped = c.dropped.load(std::memory_order_relaxed);
  s.bad_requests = c.bad_requests.load(std::memory_order_relaxed);
  s.http_requests = c.http_requests.load(std::memory_order_relaxed);
  s.commands = c.commands.load(std::memory_order_relaxed);
  return s;
}

}  // namespace anim::foxglove
