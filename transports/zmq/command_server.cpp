#include "transports/zmq/command_server.hpp"

#include <vector>
#include <zmq_addon.hpp>

namespace anim::zmqt {

Result<std::unique_ptr<CommandServer>> CommandServer::bind(zmq::context_t& ctx,
                                                           const CommandServerParams& p) {
  if (Status st = check_bind(p.endpoint, p.security.curve(), p.security.allow_insecure_remote,
                             "[zmq] command", nullptr);
      !st)
    return st;
  try {
    zmq::socket_t s(ctx, zmq::socket_type::router);
    apply_server_security(s, p.security, "[zmq] command");
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::maxmsgsize, p.max_message_bytes);
    s.set(zmq::sockopt::sndhwm, 100);
    s.bind(p.endpoint);
    std::string ep = s.get(zmq::sockopt::last_endpoint);
    return std::unique_ptr<CommandServer>(new CommandServer(std::move(s), std::move(ep)));
  } catch (const zmq::error_t& e) {
    return error(Errc::kUnavailable,
                 "command socket: cannot bind " + p.endpoint + ": " + e.what() +
                     " (is another motiond running? change [zmq] command in the config)");
  }
}

bool CommandServer::handle_one(const Handler& handler, const FramingError& framing_error) {
  std::vector<zmq::message_t> parts;
  zmq::recv_result_t r;
  try {
    r = zmq::recv_multipart(sock_, std::back_inserter(parts), zmq::recv_flags::dontwait);
  } catch (const zmq::error_t&) {
    return false;
  }
  if (!r || parts.empty()) return false;
  // ROUTER prepends the peer identity. REQ peers add an empty delimiter; DEALER peers may not.
  std::vector<zmq::message_t> envelope;
  envelope.push_back(std::move(parts[0]));
  size_t body = 1;
  if (parts.size() >= 2 && parts[1].size() == 0) {
    envelope.emplace_back();
    body = 2;
  }
  std::string reply;
  if (parts.size() - body != 1) {
    reply = framing_error("expected exactly one payload frame, got " +
                          std::to_string(parts.size() - body));
  } else {
    reply =
        handler(std::string_view(static_cast<const char*>(parts[body].data()), parts[body].size()));
  }
  try {
    for (auto& e : envelope) sock_.send(e, zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    sock_.send(zmq::buffer(reply), zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // The peer went away: nothing to reply to.
  }
  return true;
}

int CommandServer::poll_once(int timeout_ms, const Handler& handler,
                             const FramingError& framing_error, int extra_fd, bool* extra_ready) {
  zmq::pollitem_t items[2] = {{sock_.handle(), 0, ZMQ_POLLIN, 0},
                              {nullptr, extra_fd, ZMQ_POLLIN, 0}};
  const int n_items = extra_fd >= 0 ? 2 : 1;
  if (extra_ready) *extra_ready = false;
  try {
    zmq::poll(items, static_cast<size_t>(n_items), std::chrono::milliseconds(timeout_ms));
  } catch (const zmq::error_t&) {
    return 0;  // EINTR
  }
  if (n_items == 2 && (items[1].revents & ZMQ_POLLIN) && extra_ready) *extra_ready = true;
  int handled = 0;
  // Bounded so a flood of requests cannot starve signal handling.
  while (handled < 64 && handle_one(handler, framing_error)) ++handled;
  return handled;
}

Result<std::string> request(zmq::context_t& ctx, const std::string& endpoint,
                            std::string_view payload, int timeout_ms, const ClientCurve& curve) {
  try {
    zmq::socket_t s(ctx, zmq::socket_type::req);
    apply_client_curve(s, curve);
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::rcvtimeo, timeout_ms);
    s.set(zmq::sockopt::sndtimeo, timeout_ms);
    s.connect(endpoint);
    if (!s.send(zmq::buffer(payload.data(), payload.size()), zmq::send_flags::none))
      return error(Errc::kUnavailable, "send to " + endpoint + " timed out");
    zmq::message_t m;
    if (!s.recv(m, zmq::recv_flags::none))
      return error(Errc::kUnavailable,
                   "no reply from " + endpoint + " within " + std::to_string(timeout_ms) +
                       " ms (is motiond running?" +
                       (curve.enabled() ? " With CURVE: is --server-key the server's "
                                          "public key, and is this client's public key "
                                          "on its allowlist?)"
                                        : ")"));
    return std::string(static_cast<const char*>(m.data()), m.size());
  } catch (const zmq::error_t& e) {
    return error(Errc::kUnavailable, std::string("zmq: ") + e.what());
  }
}

}  // namespace anim::zmqt
