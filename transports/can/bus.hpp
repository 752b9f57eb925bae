#pragma once
// A CAN bus endpoint: SocketCAN interface or the simulated bus. All calls are non-blocking
// except wait(), which the receiving side (recorder, simulated motors) uses to sleep.
#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "runtime/core/status.hpp"
#include "transports/can/can_frame.hpp"

namespace anim::transports::can {

struct RxMeta {
  std::int64_t t_wall_ns = 0;       // CLOCK_REALTIME at reception (what candump logs)
  std::int64_t t_mono_ns = 0;       // CLOCK_MONOTONIC at reception
  std::int64_t t_sent_mono_ns = 0;  // simulated bus only: sender's CLOCK_MONOTONIC, else 0
  std::int64_t t_sent_wall_ns = 0;  // simulated bus only: sender's CLOCK_REALTIME, else 0
};

struct BusStats {
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_dropped = 0;    // frames lost on the TX side (queue full, injected loss)
  std::uint64_t tx_coalesced = 0;  // queued frames replaced by a newer one for the same id
  std::uint64_t rx_frames = 0;
  std::uint64_t rx_gaps = 0;  // simulated bus: frames missing in a sender's sequence
  std::uint64_t error_frames = 0;
  std::uint64_t bus_off_events = 0;
  int last_errno = 0;
  int link_errno = 0;  // see CanBus::link_error()
  bool bus_off = false;
  std::string state;  // "ok", "error-warning", "error-passive", "bus-off", ...
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  // Name written into candump logs (interface name, e.g. "can0", or the simulated bus name).
  virtual std::string_view iface() const = 0;
  // Sends frames in order; never blocks. Returns how many were handed to the bus (the rest were
  // dropped or are queued latest-wins; see stats()).
  virtual std::size_t send(std::span<const CanFrame> frames) noexcept = 0;
  std::size_t send(const CanFrame& f) noexcept { return send(std::span<const CanFrame>(&f, 1)); }
  // Receives one frame if one is ready (error frames included when subscribed); never blocks.
  virtual bool receive(CanFrame& out, RxMeta* meta) noexcept = 0;
  // Sleeps until a frame may be ready or the timeout passes. Returns false on timeout.
  virtual bool wait(std::chrono::microseconds timeout) noexcept = 0;
  // Retries queued frames (SocketCAN latest-wins queue); cheap when nothing is queued.
  virtual void flush() noexcept {}
  virtual BusStats stats() const = 0;
  // errno of the last write refused because the interface itself is gone or down (see
  // link_gone()), 0 again after a write succeeds. Cheap (the sink checks it after every send):
  // while it is set, frames reach no motor, which no drop counter would make obvious.
  virtual int link_error() const noexcept { return 0; }
  // File descriptor for epoll (readable when frames may be ready), -1 if none.
  virtual int fd() const = 0;
};

struct BusOptions {
  bool fd_frames = false;             // enable CAN FD (SocketCAN)
  bool receive_errors = true;         // subscribe to error frames (SocketCAN)
  bool receive_own = false;           // receive our own frames (SocketCAN loopback)
  std::size_t tx_pending_slots = 64;  // latest-wins queue capacity (SocketCAN)
};

// Opens a bus from a spec:
//   sim:NAME[?loss=P&latency_us=N&seed=S]   simulated bus (Unix datagram sockets)
//   socketcan:IFACE[?fd=1]  or just IFACE   Linux SocketCAN (can0, vcan0, ...)
Result<std::unique_ptr<CanBus>> open_bus(std::string_view spec, const BusOptions& opts = {});

// Write errors that mean the interface is gone or down rather than busy: ENODEV (a USB-CAN
// adapter unplugged or re-enumerated: the socket stays bound to an ifindex that no longer
// exists), ENETDOWN (`ip link set down`, bus-off without restart-ms), ENXIO.
bool link_gone(int err) noexcept;
// "ENODEV (No such device)" for the errors above, else strerror's text.
std::string describe_link_error(int err);

std::int64_t now_mono_ns() noexcept;
std::int64_t now_wall_ns() noexcept;

}  // namespace anim::transports::can
