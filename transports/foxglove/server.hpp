#pragma once
// A foxglove.websocket.v1 server on Boost.Beast: one I/O thread serves every client; channels
// are fixed at creation. Each client has a bounded send queue: when it is full (slow client,
// full TCP window) new messages for that client are dropped and counted, never queued without
// bound, and nothing here ever waits on a client. Bad input gets a "status" message (malformed
// or unsupported ops, unknown ids) or a close (frames over the size limit: close code 1009;
// too many clients: HTTP 503 before the upgrade). Plain HTTP requests on the same port serve the
// viewer page (GET / and /assets/*, from web_root) and POST /api/command (docs/protocol.md
// "Viewer page (HTTP)"); one request per connection.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/foxglove/protocol.hpp"

namespace anim::foxglove {

struct ServerParams {
  std::string host = "127.0.0.1";
  uint16_t port = 8765;  // 0: any free port (tests; port() tells which)
  std::string name = "motiond";
  std::vector<std::pair<std::string, std::string>> metadata;  // serverInfo.metadata
  size_t max_clients = 8;                                     // more get HTTP 503
  size_t max_incoming_bytes = 64 * 1024;  // larger client frames close the connection (1009)
  size_t max_subscriptions = 256;         // per client
  size_t max_queued_messages = 64;        // per client send queue
  size_t max_queued_bytes = 4 << 20;      // per client send queue
  std::chrono::milliseconds handshake_timeout{10000};
  // The viewer page: a folder with index.html and assets/ ("" or no index.html: GET / answers
  // 503 with web_missing).
  std::string web_root;
  std::string web_missing = "motiond: the viewer page is not built";
  size_t max_command_bytes = 16 * 1024;  // larger POST bodies get HTTP 413
  // POST /api/command: msgpack request -> msgpack reply, run on the I/O thread (so it must not
  // block for long). Empty: the endpoint answers 404.
  std::function<std::string(std::string_view)> command;
};

struct ServerStats {
  uint64_t clients = 0;        // connected WebSocket clients now
  uint64_t connections = 0;    // accepted upgrades since start
  uint64_t refused = 0;        // connections refused (limit, not a foxglove upgrade)
  uint64_t messages_sent = 0;  // WebSocket messages written
  uint64_t bytes_sent = 0;
  uint64_t dropped = 0;        // messages dropped at a full client queue
  uint64_t bad_requests = 0;   // ops answered with an error/warning status
  uint64_t http_requests = 0;  // plain HTTP requests answered (page, assets, commands, errors)
  uint64_t commands = 0;       // POST /api/command bodies handed to the command handler
};

class Server {
 public:
  // Binds and listens (so a busy port fails here, with the address in the message); channel
  // ids are taken from the channels as given.
  static Result<std::unique_ptr<Server>> create(ServerParams p, std::vector<Channel> channels);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Starts the I/O thread; on_timer runs on it every `period` (the caller feeds publish()
  // from there, so everything that touches clients stays on one thread).
  void start(std::function<void()> on_timer, std::chrono::milliseconds period);
  // The same, on_timer returning how long to wait before its next call (at least 100 us).
  void start(std::function<std::chrono::nanoseconds()> on_timer);
  void stop();  // idempotent; closes every connection
  uint16_t port() const;
  std::string address() const;  // "ws://host:port" (the bound port); any thread

  // I/O thread only (inside on_timer). A payload is shared by all its subscribers.
  bool has_subscribers(uint32_t channel_id) const;
  void publish(uint32_t channel_id, uint64_t timestamp_ns,
               const std::shared_ptr<const std::string>& payload);

  ServerStats stats() const;  // any thread

  struct Impl;  // server.cpp (public only so that its per-client sessions can name it)

 private:
  Server() = default;
  std::unique_ptr<Impl> impl_;
};

}  // namespace anim::foxglove
