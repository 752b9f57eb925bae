#pragma once
// The pose stream's PUB socket: [topic, payload] multipart messages, never blocking (a full
// subscriber queue drops, counted), LINGER 0 so shutdown never hangs, small HWM for freshness.
// Use from one thread (the publisher thread) after construction.
#include <atomic>
#include <memory>
#include <string>
#include <string_view>
#include <zmq.hpp>

#include "runtime/core/status.hpp"
#include "transports/zmq/security.hpp"

namespace anim::zmqt {

struct PubParams {
  std::string endpoint = "tcp://127.0.0.1:5561";
  int sndhwm = 10;        // messages per subscriber
  BindSecurity security;  // as CommandServerParams::security
};

class PubSocket {
 public:
  static Result<std::unique_ptr<PubSocket>> bind(zmq::context_t& ctx, const PubParams& p);
  // Non-blocking; false when the message was dropped (HWM or error). RT-friendly.
  bool send(std::string_view topic, std::string_view payload) noexcept;
  uint64_t sent() const { return sent_.load(); }
  uint64_t dropped() const { return dropped_.load(); }
  const std::string& endpoint() const { return endpoint_; }

 private:
  PubSocket(zmq::socket_t s, std::string ep) : sock_(std::move(s)), endpoint_(std::move(ep)) {}
  zmq::socket_t sock_;
  std::string endpoint_;
  std::atomic<uint64_t> sent_{0}, dropped_{0};
};

}  // namespace anim::zmqt
