#include "transports/zmq/security.hpp"

#include <arpa/inet.h>
#include <zmq.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <zmq_addon.hpp>

#include "transports/zmq/curve_keys.hpp"

namespace anim::zmqt {
namespace {

bool loopback_host(std::string host) {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  if (host == "localhost") return true;
  in_addr a4{};
  if (inet_pton(AF_INET, host.c_str(), &a4) == 1) return (ntohl(a4.s_addr) >> 24) == 127;
  in6_addr a6{};
  if (inet_pton(AF_INET6, host.c_str(), &a6) == 1) return IN6_IS_ADDR_LOOPBACK(&a6);
  return false;
}

std::array<uint8_t, 32> decode_key(const std::string& z85) {
  std::array<uint8_t, 32> k{};
  zmq_z85_decode(k.data(), z85.c_str());
  return k;
}

std::string z85_of(const uint8_t* key32) {
  char out[kZ85KeyChars + 1];
  if (!zmq_z85_encode(out, key32, 32)) return "?";
  return out;
}

}  // namespace

bool is_local_endpoint(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  const std::string addr = endpoint.substr(6);
  const size_t colon = addr.rfind(':');
  if (colon == std::string::npos) return false;
  return loopback_host(addr.substr(0, colon));
}

Status check_security_config(const SecurityConfig& s) {
  if (s.curve() && s.clients_file.empty())
    return error(Errc::kInvalidArgument,
                 "[zmq] curve_secret_key_file is set but [zmq] curve_clients_file is not: CURVE "
                 "needs the allowlist of client public keys (one public-key = \"...\" line per "
                 "client, e.g. cat client.pub >> clients.allow)");
  if (!s.curve() && !s.clients_file.empty())
    return error(Errc::kInvalidArgument,
                 "[zmq] curve_clients_file is set but [zmq] curve_secret_key_file is not: the "
                 "allowlist is enforced only with the server's CURVE key (motionctl keygen)");
  if (s.curve() && zmq_has("curve") == 0)
    return error(Errc::kUnsupported,
                 "[zmq] curve_secret_key_file is set but this libzmq has no CURVE support");
  return Status::ok();
}

Status check_bind(const std::string& endpoint, bool curve, bool allow_insecure_remote,
                  const std::string& key, std::string* warning) {
  if (curve || is_local_endpoint(endpoint)) return Status::ok();
  if (!allow_insecure_remote)
    return error(Errc::kInvalidArgument,
                 key + " = \"" + endpoint +
                     "\" is not a loopback address and CURVE is off: anyone who reaches it "
                     "could send commands or read the stream. Refusing to bind. Set [zmq] "
                     "curve_secret_key_file (motionctl keygen BASE writes BASE.key) and [zmq] "
                     "curve_clients_file (the clients' public keys), or set [zmq] "
                     "allow_insecure_remote = true to accept an open port; or bind 127.0.0.1 "
                     "and tunnel (ssh -L)");
  if (warning)
    *warning = "ZMQ OPEN TO THE NETWORK: [zmq] allow_insecure_remote = true binds " + key + " " +
               endpoint +
               " without CURVE: no authentication, no encryption; anyone who reaches it can "
               "send commands and read the stream";
  return Status::ok();
}

Result<ServerKeys> load_server_keys(const SecurityConfig& s) {
  if (Status st = check_security_config(s); !st) return st;
  if (!s.curve()) return ServerKeys{};
  auto kp = load_secret_key_file(s.secret_key_file);
  if (!kp) return error(kp.status().code(), "[zmq] curve_secret_key_file: " + kp.message());
  auto clients = load_allowlist_file(s.clients_file);
  if (!clients)
    return error(clients.status().code(), "[zmq] curve_clients_file: " + clients.message());
  ServerKeys k;
  k.secret_key = std::move(kp->secret_key);
  k.public_key = std::move(kp->public_key);
  k.clients = std::move(*clients);
  return k;
}

void apply_server_security(zmq::socket_t& sock, const BindSecurity& s, const std::string& name) {
  if (!s.curve()) return;
  sock.set(zmq::sockopt::curve_server, true);
  sock.set(zmq::sockopt::curve_secretkey, s.curve_secret_key);
  sock.set(zmq::sockopt::zap_domain, std::string(kZapDomain));
  if (s.zap) s.zap->watch(sock, name);
}

Result<ClientCurve> load_client_curve(const std::string& server_key_file,
                                      const std::string& client_key_file) {
  if (server_key_file.empty() && client_key_file.empty()) return ClientCurve{};
  if (server_key_file.empty() || client_key_file.empty())
    return error(Errc::kInvalidArgument,
                 "CURVE needs both --server-key (the server's .pub file) and --key (this "
                 "client's .key file, from motionctl keygen)");
  if (zmq_has("curve") == 0) return error(Errc::kUnsupported, "this libzmq has no CURVE support");
  auto server = load_public_key_file(server_key_file);
  if (!server) return error(server.status().code(), "--server-key: " + server.message());
  auto kp = load_secret_key_file(client_key_file);
  if (!kp) return error(kp.status().code(), "--key: " + kp.message());
  ClientCurve c;
  c.server_key = std::move(*server);
  c.public_key = std::move(kp->public_key);
  c.secret_key = std::move(kp->secret_key);
  return c;
}

void apply_client_curve(zmq::socket_t& sock, const ClientCurve& c) {
  if (!c.enabled()) return;
  sock.set(zmq::sockopt::curve_serverkey, c.server_key);
  sock.set(zmq::sockopt::curve_publickey, c.public_key);
  sock.set(zmq::sockopt::curve_secretkey, c.secret_key);
}

namespace {

// The allowlist as the handler looks keys up, or why these keys cannot be one.
Result<std::shared_ptr<const std::set<std::array<uint8_t, 32>>>> key_set(
    const std::vector<std::string>& clients_z85) {
  auto set = std::make_shared<std::set<std::array<uint8_t, 32>>>();
  for (const auto& c : clients_z85) {
    if (!is_z85_key(c)) return error(Errc::kInvalidArgument, "ZAP: not a Z85 public key");
    set->insert(decode_key(c));
  }
  return std::shared_ptr<const std::set<std::array<uint8_t, 32>>>(std::move(set));
}

}  // namespace

Result<std::unique_ptr<ZapHandler>> ZapHandler::start(zmq::context_t& ctx,
                                                      const std::vector<std::string>& clients_z85,
                                                      std::string domain) {
  auto allowed = key_set(clients_z85);
  if (!allowed) return allowed.status();
  try {
    zmq::socket_t s(ctx, zmq::socket_type::rep);
    s.set(zmq::sockopt::linger, 0);
    // Bound here, on the caller's thread, so that it is in place before any CURVE socket binds.
    s.bind("inproc://zeromq.zap.01");
    std::unique_ptr<ZapHandler> h(
        new ZapHandler(ctx, std::move(s), std::move(*allowed), std::move(domain)));
    // The thread start is the memory barrier libzmq asks for when a socket changes threads.
    h->thread_ = std::thread([p = h.get()] { p->run(); });
    return h;
  } catch (const zmq::error_t& e) {
    return error(Errc::kUnavailable,
                 std::string("ZAP handler: cannot bind inproc://zeromq.zap.01: ") + e.what() +
                     " (a second handler in the same context?)");
  }
}

ZapStats ZapHandler::stats() const {
  ZapStats s;
  s.clients = allowed()->size();
  s.accepted = accepted_.load();
  s.refused_unknown_key = refused_unknown_key_.load();
  s.refused_mechanism = refused_mechanism_.load();
  s.refused_other = refused_other_.load();
  s.refused = s.refused_unknown_key + s.refused_mechanism + s.refused_other;
  s.reloads = reloads_.load();
  s.reload_errors = reload_errors_.load();
  s.handshake_succeeded = succeeded_.load();
  s.handshake_failed_mechanism = failed_mechanism_.load();
  s.handshake_failed_crypto = failed_crypto_.load();
  s.handshake_failed_protocol = failed_protocol_.load();
  s.handshake_failed_other = failed_other_.load();
  s.handshake_failed = s.handshake_failed_mechanism + s.handshake_failed_crypto +
                       s.handshake_failed_protocol + s.handshake_failed_other;
  s.handshake_failed_auth = failed_auth_.load();
  return s;
}

Result<AllowlistChange> ZapHandler::replace_clients(const std::vector<std::string>& clients_z85) {
  auto next = key_set(clients_z85);
  if (next && (*next)->empty())
    next = error(Errc::kInvalidArgument, "ZAP: an empty allowlist would refuse every client");
  if (!next) {
    reload_errors_.fetch_add(1);
    return next.status();
  }
  AllowlistChange c;
  std::shared_ptr<const KeySet> old;
  {
    std::lock_guard<std::mutex> l(allowed_mu_);
    old = std::move(allowed_);
    allowed_ = *next;
  }
  // The comparison and the old set's release happen here, off the handler's lock.
  c.clients = (*next)->size();
  for (const Key& k : **next) c.added += old->count(k) ? 0 : 1;
  for (const Key& k : *old) c.removed += (*next)->count(k) ? 0 : 1;
  reloads_.fetch_add(1);
  return c;
}

Result<AllowlistChange> ZapHandler::reload_clients_file(const std::string& path) {
  auto keys = load_allowlist_file(path);
  if (!keys) {
    reload_errors_.fetch_add(1);
    return keys.status();
  }
  return replace_clients(*keys);
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

// The monitor events read (libzmq's socket monitor, v1 format). MONITOR_STOPPED says the
// watched socket closed, so its reader can go.
constexpr int kMonitorEvents = ZMQ_EVENT_HANDSHAKE_SUCCEEDED |
                               ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
                               ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                               ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_MONITOR_STOPPED;

void ZapHandler::watch(zmq::socket_t& sock, std::string name) {
  // Not cppzmq's monitor_t: its destructor stops the monitor through the watched socket, which
  // by then may be closed or in use on another thread. This reader only ever touches its own
  // PAIR, and libzmq ends the monitor when the watched socket closes.
  std::string ep;
  {
    std::lock_guard<std::mutex> l(watch_mu_);
    ep = "inproc://anim-zap-monitor-" + std::to_string(reinterpret_cast<uintptr_t>(this)) + "-" +
         std::to_string(watched_++);
  }
  if (zmq_socket_monitor(sock.handle(), ep.c_str(), kMonitorEvents) != 0) throw zmq::error_t();
  // Connected here, before the socket binds, so that no handshake event is ever sent with
  // nobody connected (libzmq sends them blocking, on its I/O thread). Events queue in the pair
  // until the handler thread takes the reader over (at its next poll, within 50 ms) and from
  // then on are read as they come.
  zmq::socket_t reader(ctx_, zmq::socket_type::pair);
  reader.set(zmq::sockopt::linger, 0);
  reader.connect(ep);
  std::lock_guard<std::mutex> l(watch_mu_);  // also the hand-over's memory barrier
  pending_.push_back({std::move(reader), std::move(name)});
}

bool ZapHandler::drain(Monitor& m) {
  // Bounded so a burst of reconnecting clients cannot keep ZAP requests waiting.
  for (int i = 0; i < 256; ++i) {
    std::vector<zmq::message_t> ev;
    if (!zmq::recv_multipart(m.reader, std::back_inserter(ev), zmq::recv_flags::dontwait))
      return true;
    // Frame 1: the event (uint16) and its value (uint32), native order; frame 2: the endpoint.
    if (ev.size() != 2 || ev[0].size() != 6) continue;
    uint16_t event = 0;
    uint32_t value = 0;
    std::memcpy(&event, ev[0].data(), 2);
    std::memcpy(&value, static_cast<const char*>(ev[0].data()) + 2, 4);
    std::string why;
    switch (event) {
      case ZMQ_EVENT_HANDSHAKE_SUCCEEDED:
        succeeded_.fetch_add(1, std::memory_order_relaxed);
        continue;
      case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:  // ZAP's answer: counted as refused already
        failed_auth_.fetch_add(1, std::memory_order_relaxed);
        continue;
      case ZMQ_EVENT_MONITOR_STOPPED:
        return false;
      case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
        failed_other_.fetch_add(1, std::memory_order_relaxed);
        why = "connection closed or timed out during the handshake";
        break;
      case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
        if (value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH) {
          failed_mechanism_.fetch_add(1, std::memory_order_relaxed);
          why = "a client without CURVE keys (NULL or PLAIN mechanism)";
        } else if (value == ZMQ_PROTOCOL_ERROR_ZMTP_CRYPTOGRAPHIC) {
          failed_crypto_.fetch_add(1, std::memory_order_relaxed);
          why =
              "a handshake the server key cannot decrypt (the client has the wrong server "
              "public key?)";
        } else {
          failed_protocol_.fetch_add(1, std::memory_order_relaxed);
          char hex[16];
          std::snprintf(hex, sizeof hex, "0x%08x", value);
          why = std::string("ZMTP protocol error ") + hex;
        }
        break;
      default:
        continue;
    }
    std::lock_guard<std::mutex> l(report_mu_);
    last_failed_ = why + " on " + (m.name.empty() ? "" : m.name + " ") + ev[1].to_string();
  }
  return true;
}

void ZapHandler::run() {
  std::vector<zmq::pollitem_t> items;
  while (!stop_) {
    {
      std::lock_guard<std::mutex> l(watch_mu_);
      for (Monitor& m : pending_) monitors_.push_back(std::move(m));
      pending_.clear();
    }
    items.assign(1, {sock_.handle(), 0, ZMQ_POLLIN, 0});
    for (Monitor& m : monitors_) items.push_back({m.reader.handle(), 0, ZMQ_POLLIN, 0});
    try {
      // The timeout bounds how long the destructor waits for the thread.
      zmq::poll(items.data(), items.size(), std::chrono::milliseconds(50));
      if (items[0].revents & ZMQ_POLLIN) {
        std::vector<zmq::message_t> req;
        if (zmq::recv_multipart(sock_, std::back_inserter(req), zmq::recv_flags::dontwait))
          handle(req);
      }
      // Backwards, so that erasing a stopped monitor leaves the earlier indices valid.
      for (size_t i = monitors_.size(); i-- > 0;)
        if ((items[i + 1].revents & ZMQ_POLLIN) && !drain(monitors_[i]))
          monitors_.erase(monitors_.begin() + static_cast<std::ptrdiff_t>(i));
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) return;
      // EINTR and the like: poll again.
    }
  }
}

void ZapHandler::handle(std::vector<zmq::message_t>& req) {
  // RFC 27 request: version, request id, domain, address, identity, mechanism, credentials.
  auto str = [&](size_t i) { return i < req.size() ? req[i].to_string() : std::string(); };
  const std::string request_id = str(1);
  std::string code = "400", text = "refused", user;
  std::string reason;
  std::atomic<uint64_t>* counter = &refused_other_;  // which refusal counter, if refused
  if (req.size() < 6 || str(0) != "1.0") {
    code = "500";
    text = "malformed ZAP request";
    reason = text;
  } else if (str(2) != domain_) {
    reason = "ZAP domain \"" + str(2) + "\"";
  } else if (str(5) != "CURVE") {
    reason = "mechanism " + str(5) + " (CURVE required)";
    counter = &refused_mechanism_;
  } else if (req.size() != 7 || req[6].size() != 32) {
    reason = "malformed CURVE credentials";
  } else {
    Key k{};
    std::memcpy(k.data(), req[6].data(), 32);
    user = z85_of(k.data());
    if (allowed()->count(k)) {
      code = "200";
      text = "OK";
    } else {
      reason = "client key " + user + " is not on the allowlist";
      counter = &refused_unknown_key_;
    }
  }
  if (code == "200") {
    accepted_.fetch_add(1);
  } else {
    counter->fetch_add(1);
    user.clear();
    std::lock_guard<std::mutex> l(report_mu_);
    last_refused_ = reason + (str(3).empty() ? "" : " from " + str(3));
  }
  // Reply: version, request id, status code, status text, user id (the client's Z85 key, which
  // libzmq attaches to its messages as "User-Id"), metadata (none).
  std::array<zmq::const_buffer, 6> reply = {zmq::str_buffer("1.0"), zmq::buffer(request_id),
                                            zmq::buffer(code),      zmq::buffer(text),
                                            zmq::buffer(user),      zmq::const_buffer(nullptr, 0)};
  try {
    zmq::send_multipart(sock_, reply);
  } catch (const zmq::error_t&) {
    // ETERM at shutdown: nothing waits for this handshake any more.
  }
}

std::string ZapHandler::take_refusal_report() {
  const uint64_t n = refused();
  const std::array<uint64_t, 4> f = {failed_mechanism_.load(), failed_crypto_.load(),
                                     failed_protocol_.load(), failed_other_.load()};
  static constexpr std::array<const char*, 4> kCause = {"without CURVE",
                                                        "undecryptable (wrong server key?)",
                                                        "protocol error", "closed or timed out"};
  auto handshakes = [](uint64_t k) {
    return std::to_string(k) + " handshake" + (k == 1 ? "" : "s");
  };
  std::lock_guard<std::mutex> l(report_mu_);
  std::string out;
  if (n != reported_)
    out = "CURVE: refused " + handshakes(n - reported_) +
          " since the last report; last: " + last_refused_;
  uint64_t failed = 0;
  std::string causes;
  for (size_t i = 0; i < f.size(); ++i) {
    const uint64_t k = f[i] - reported_failed_[i];
    if (k == 0) continue;
    failed += k;
    causes += (causes.empty() ? "" : ", ") + std::to_string(k) + " " + kCause[i];
  }
  if (failed > 0)
    out += (out.empty() ? "CURVE: " : "; ") + handshakes(failed) +
           " failed before the allowlist check since the last report (" + causes +
           "); last: " + last_failed_;
  reported_ = n;
  reported_failed_ = f;
  return out;
}

}  // namespace anim::zmqt
