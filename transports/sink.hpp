#pragma once
// The one transport interface shared by ZeroMQ, CAN (SocketCAN / simulated bus) and VMC.
//
// Contract (the daemon relies on every point):
//   - open() does all setup that may allocate, block briefly or fail (binding sockets, reading
//     config, preallocating buffers). It returns a Status naming what failed. Calling send()
//     before a successful open() returns SendResult::kClosed.
//   - send() is called from the single publish thread, once per OutputFrame. It never blocks,
//     never allocates on the steady-state path, never throws. If the transport cannot take the
//     frame right now (full queue, EAGAIN, ENOBUFS, HWM reached) it drops or coalesces it, counts
//     it and returns kDropped: a slow or failing transport must never stall the others.
//   - poll() (optional) lets a sink do non-blocking housekeeping such as draining motor replies
//     or error frames; the daemon calls it regularly from the publish thread. Never blocks.
//   - stats() may be called from any thread (metrics endpoint) concurrently with send(); sinks
//     keep counters in SinkCounters (atomics) and return a snapshot.
//   - close() releases OS resources; idempotent; after it send() returns kClosed. Robot sinks
//     send their "safe stop" frames (e.g. MIT exit-motor-mode) here when so configured.
//
// Each transport provides a factory function in its own header, e.g.
//   Result<std::unique_ptr<Sink>> anim::transports::can::make_can_sink(const CanSinkConfig&);
// and the daemon builds any combination of sinks from its config.
#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>

#include "runtime/core/status.hpp"
#include "transports/output_frame.hpp"

namespace anim::transports {

enum class SendResult : std::uint8_t {
  kSent = 0,  // handed to the OS / queue (not a delivery guarantee)
  kDropped,   // would block or queue full: dropped/coalesced, counted in frames_dropped
  kSkipped,   // frame holds nothing this sink sends (e.g. no robot joints for CAN)
  kError,     // transport failure (errno recorded in stats); the sink stays usable
  kClosed,    // not open
};

constexpr std::string_view to_string(SendResult r) {
  switch (r) {
    case SendResult::kSent:
      return "sent";
    case SendResult::kDropped:
      return "dropped";
    case SendResult::kSkipped:
      return "skipped";
    case SendResult::kError:
      return "error";
    case SendResult::kClosed:
      return "closed";
  }
  return "unknown";
}

// Snapshot of a sink's counters; plain values, cheap to copy.
struct SinkStats {
  std::uint64_t frames_sent = 0;     // OutputFrames accepted (kSent)
  std::uint64_t frames_dropped = 0;  // kDropped
  std::uint64_t frames_skipped = 0;  // kSkipped
  std::uint64_t errors = 0;  // kError results plus asynchronous errors (e.g. CAN error frames)
  std::uint64_t messages_sent = 0;  // wire messages (ZMQ messages, CAN frames, UDP datagrams)
  std::uint64_t bytes_sent = 0;     // payload bytes on the wire
  int last_errno = 0;               // errno of the most recent failure, 0 if none
  bool healthy = true;              // false while the sink considers its link broken (bus-off...)
  std::string detail;               // short human-readable state, e.g. "bus-off" (not hot path)
};

// Lock-free counters a sink updates from send() and snapshots in stats().
struct SinkCounters {
  std::atomic<std::uint64_t> frames_sent{0};
  std::atomic<std::uint64_t> frames_dropped{0};
  std::atomic<std::uint64_t> frames_skipped{0};
  std::atomic<std::uint64_t> errors{0};
  std::atomic<std::uint64_t> messages_sent{0};
  std::atomic<std::uint64_t> bytes_sent{0};
  std::atomic<int> last_errno{0};
  std::atomic<bool> healthy{true};

  // Counts one send() outcome and returns it, so sinks can write `return counters_.count(r);`.
  SendResult count(SendResult r) noexcept {
    switch (r) {
      case SendResult::kSent:
        frames_sent.fetch_add(1, std::memory_order_relaxed);
        break;
      case SendResult::kDropped:
        frames_dropped.fetch_add(1, std::memory_order_relaxed);
        break;
      case SendResult::kSkipped:
        frames_skipped.fetch_add(1, std::memory_order_relaxed);
        break;
      case SendResult::kError:
        errors.fetch_add(1, std::memory_order_relaxed);
        break;
      case SendResult::kClosed:
        break;
    }
    return r;
  }
  void record_error(int err) noexcept {
    errors.fetch_add(1, std::memory_order_relaxed);
    last_errno.store(err, std::memory_order_relaxed);
  }
  SinkStats snapshot() const {
    SinkStats s;
    s.frames_sent = frames_sent.load(std::memory_order_relaxed);
    s.frames_dropped = frames_dropped.load(std::memory_order_relaxed);
    s.frames_skipped = frames_skipped.load(std::memory_order_relaxed);
    s.errors = errors.load(std::memory_order_relaxed);
    s.messages_sent = messages_sent.load(std::memory_order_relaxed);
    s.bytes_sent = bytes_sent.load(std::memory_order_relaxed);
    s.last_errno = last_errno.load(std::memory_order_relaxed);
    s.healthy = healthy.load(std::memory_order_relaxed);
    return s;
  }
};

class Sink {
 public:
  virtual ~Sink() = default;
  Sink() = default;
  Sink(const Sink&) = delete;
  Sink& operator=(const Sink&) = delete;

  // Stable instance name for logs and metrics labels, e.g. "zmq:tcp://127.0.0.1:5555",
  // "can:sim:robot", "vmc:127.0.0.1:39539".
  virtual std::string_view name() const = 0;
  virtual Status open() = 0;
  virtual SendResult send(const OutputFrame& frame) noexcept = 0;
  virtual void poll() noexcept {}
  virtual SinkStats stats() const = 0;
  virtual void close() noexcept = 0;
};

}  // namespace anim::transports
