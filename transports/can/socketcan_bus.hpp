#pragma once
// Linux SocketCAN (CAN_RAW) backend. Non-blocking: a write that fails with ENOBUFS/EAGAIN puts
// the frame into a latest-wins queue keyed by CAN id, retried on the next send()/flush(), so a
// full TX queue never stalls the publisher and never builds a stale backlog. Error frames are
// decoded into the bus state (bus-off is reported, not hidden).
//
// On machines without AF_CAN (our build machines: EAFNOSUPPORT) open() fails with a message
// saying so. Unit tests use adopt() with a SOCK_SEQPACKET socketpair that carries struct
// can_frame / canfd_frame records; the real kernel path (vcan, CAN FD, error frames, ENOBUFS
// from a qdisc) is tested under qemu with a Debian kernel (tests/transports/can/qemu/).
#include <memory>
#include <string>

#include "transports/can/bus.hpp"
#include "transports/can/can_error.hpp"
#include "transports/can/latest_wins.hpp"

namespace anim::transports::can {

// Conversion to/from the kernel structs; returns the byte size (16 = CAN_MTU, 72 = CANFD_MTU).
std::size_t to_kernel_frame(const CanFrame& f, void* buf72);
// Parses a read of `n` bytes (16 or 72); false for other sizes.
bool from_kernel_frame(const void* buf, std::size_t n, CanFrame* out);

class SocketCanBus final : public CanBus {
 public:
  static Result<std::unique_ptr<SocketCanBus>> open(const std::string& iface,
                                                    const BusOptions& opts);
  // Takes ownership of fd, which must behave like a bound CAN_RAW socket (tests).
  static std::unique_ptr<SocketCanBus> adopt(int fd, std::string iface, const BusOptions& opts);
  ~SocketCanBus() override;

  std::string_view iface() const override { return iface_; }
  using CanBus::send;
  std::size_t send(std::span<const CanFrame> frames) noexcept override;
  bool receive(CanFrame& out, RxMeta* meta) noexcept override;
  bool wait(std::chrono::microseconds timeout) noexcept override;
  void flush() noexcept override;
  BusStats stats() const override;
  int link_error() const noexcept override { return stats_.link_errno; }
  int fd() const override { return fd_; }
  BusState state() const { return state_; }
  std::size_t pending() const { return pending_.size(); }

 private:
  SocketCanBus(int fd, std::string iface, const BusOptions& opts);
  enum class Write : std::uint8_t { kOk, kBlocked, kFailed };
  Write write_one(const CanFrame& f) noexcept;
  void enqueue(const CanFrame& f) noexcept;

  int fd_ = -1;
  std::string iface_;
  BusOptions opts_;
  LatestWinsQueue pending_;
  BusState state_ = BusState::kActive;
  BusStats stats_;
};

}  // namespace anim::transports::can
