#pragma once
// The pose stream's PUB socket: [topic, payload] multipart messages, never blocking (a full
// subscriber queue drops), LINGER 0 so shutdown never hangs, small HWM for freshness.
//
// send() is the real-time tick's side: it copies the message into a bounded single-producer
// ring of bytes and wakes the socket's own sender thread, which does the zmq_send. The hop is
// there because libzmq allocates the body of every message longer than 33 bytes in zmq_send
// (zmq_msg_init_size), and the tick must not allocate; it costs a wake-up (a futex, skipped
// while the sender is busy). A full ring refuses the message (counted in dropped()), it never
// waits. Call send() from one thread at a time (the tick); the socket itself is used by the
// sender thread only after bind().
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <zmq.hpp>

#include "runtime/core/status.hpp"
#include "transports/zmq/security.hpp"

namespace anim::zmqt {

struct PubParams {
  std::string endpoint = "tcp://127.0.0.1:5561";
  int sndhwm = 10;        // messages per subscriber
  BindSecurity security;  // as CommandServerParams::security
  // Bytes of messages waiting for the sender thread (~100 poses of a 22-joint skeleton fit in
  // 64 KiB; the default holds seconds of the stream's messages).
  size_t outbox_bytes = 1 << 20;
  // > 0: the sender thread asks for SCHED_FIFO at this priority (below the tick's), so the
  // extra hop does not wait behind normal threads on a loaded machine; not permitted: normal.
  int sender_rt_priority = 0;
};

class PubSocket {
 public:
  static Result<std::unique_ptr<PubSocket>> bind(zmq::context_t& ctx, const PubParams& p);
  ~PubSocket();
  PubSocket(const PubSocket&) = delete;
  PubSocket& operator=(const PubSocket&) = delete;
  // Non-blocking, allocation-free: true when queued for the socket, false when the outbox was
  // full (or the message is larger than the outbox) and the message was dropped.
  bool send(std::string_view topic, std::string_view payload) noexcept;
  uint64_t sent() const { return sent_.load(); }  // queued for the socket
  uint64_t dropped() const { return dropped_.load(); }
  const std::string& endpoint() const { return endpoint_; }

 private:
  PubSocket(zmq::socket_t s, std::string ep, size_t outbox_bytes, int sender_rt_priority);
  void run() noexcept;  // the sender thread
  bool pop_and_send() noexcept;

  zmq::socket_t sock_;
  std::string endpoint_;
  std::unique_ptr<char[]> ring_;
  size_t mask_ = 0;
  // Byte positions (monotonic): the producer writes at head_, the sender reads at tail_.
  alignas(64) std::atomic<uint64_t> head_{0};
  alignas(64) std::atomic<uint64_t> tail_{0};
  std::atomic<uint32_t> wake_{0};  // bumped per message; the sender waits on it
  std::atomic<bool> sender_waiting_{false};
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sent_{0}, dropped_{0};
  int sender_rt_priority_ = 0;
  std::thread th_;  // last: started after everything above exists
};

}  // namespace anim::zmqt
