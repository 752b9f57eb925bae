#pragma once
// The command channel: a ROUTER socket, so REQ clients (one request in flight) and DEALER
// clients (pipelined) both work. Every request gets exactly one reply from the handler; the
// server itself only frames. Not thread-safe: use from the thread that polls it.
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <zmq.hpp>

#include "runtime/core/status.hpp"
#include "transports/zmq/security.hpp"

namespace anim::zmqt {

struct CommandServerParams {
  std::string endpoint = "tcp://127.0.0.1:5560";
  // Hard cap enforced by libzmq (ZMQ_MAXMSGSIZE): a peer sending more is disconnected without
  // a reply. Below it, over-long requests get a "too_long" reply from the codec.
  int64_t max_message_bytes = 1 << 20;
  // CURVE server key (the ZapHandler decides who may connect) or none; a non-local endpoint
  // without CURVE is refused unless allow_insecure_remote (security.hpp).
  BindSecurity security;
};

class CommandServer {
 public:
  using Handler = std::function<std::string(std::string_view request)>;
  // Returned for a request that was not a single payload frame (handler not called).
  using FramingError = std::function<std::string(const std::string& what)>;

  static Result<std::unique_ptr<CommandServer>> bind(zmq::context_t& ctx,
                                                     const CommandServerParams& p);
  // Waits up to timeout_ms for requests; also returns when extra_fd (if >= 0) is readable,
  // setting *extra_ready. Handles every request already queued. Returns the number handled.
  int poll_once(int timeout_ms, const Handler& handler, const FramingError& framing_error,
                int extra_fd = -1, bool* extra_ready = nullptr);
  // The bound endpoint with the real port (useful with tcp://127.0.0.1:*).
  const std::string& endpoint() const { return endpoint_; }

 private:
  explicit CommandServer(zmq::socket_t s, std::string ep)
      : sock_(std::move(s)), endpoint_(std::move(ep)) {}
  bool handle_one(const Handler& handler, const FramingError& framing_error);
  zmq::socket_t sock_;
  std::string endpoint_;
};

// Client side (motionctl, tests): one request, one reply, with a timeout. Uses a fresh REQ
// socket per call so a lost reply never wedges the client. With `curve` the handshake is
// CURVE; a refused handshake looks like no reply (the server says nothing to such clients).
Result<std::string> request(zmq::context_t& ctx, const std::string& endpoint,
                            std::string_view payload, int timeout_ms,
                            const ClientCurve& curve = {});

}  // namespace anim::zmqt
