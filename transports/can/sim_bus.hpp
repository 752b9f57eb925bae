#pragma once
// Simulated CAN bus for machines without vcan: every member is a UDP socket on 127.0.0.1 and
// registers itself as a file "<pid>-<n>-<port>.member" in one directory per bus
// ($ANIM_SIMCAN_DIR or /tmp/anim-simcan-<uid>, then /<name>/). A send goes to every other
// member (no hub process needed), so any number of processes can attach. Files of dead
// processes are removed by whoever rescans. (UDP rather than Unix datagram sockets: the latter
// cap a receiver's queue at net.unix.max_dgram_qlen = 10 datagrams, too few for bursts.)
// Guarantees: every frame reaches every other member that keeps draining its socket, and frames
// from one sender arrive in the order sent (loopback UDP keeps order). A receiver that falls
// behind loses datagrams; it sees that as rx_gaps in the per-sender sequence numbers. Unlike a
// real bus, frames from *different* senders may interleave differently at different receivers.
// Optional injected loss (per frame and receiver, seeded) and fixed latency for tests.
#include <netinet/in.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transports/can/bus.hpp"

namespace anim::transports::can {

struct SimBusOptions {
  std::string name;             // [A-Za-z0-9_.-]{1,32}
  double loss = 0.0;            // probability that a frame is not delivered to one receiver
  std::int64_t latency_ns = 0;  // delivery delay added at the receiver
  std::uint64_t seed = 1;       // for the loss draws
  std::string dir;              // overrides the base directory (tests)
};

// Parses "NAME?loss=0.1&latency_us=500&seed=3" (the part after "sim:").
Result<SimBusOptions> parse_sim_spec(std::string_view spec);

class SimBus final : public CanBus {
 public:
  static Result<std::unique_ptr<SimBus>> open(const SimBusOptions& opts);
  ~SimBus() override;

  std::string_view iface() const override { return opts_.name; }
  using CanBus::send;
  std::size_t send(std::span<const CanFrame> frames) noexcept override;
  bool receive(CanFrame& out, RxMeta* meta) noexcept override;
  bool wait(std::chrono::microseconds timeout) noexcept override;
  BusStats stats() const override;
  int link_error() const noexcept override { return stats_.link_errno; }
  int fd() const override { return sock_; }
  std::size_t peer_count() noexcept;  // rescans membership
  // Tests: from now on every send() fails with `err` as a vanished SocketCAN interface would
  // (e.g. ENODEV for an unplugged USB adapter); 0 plugs it back in. Same thread as send().
  void inject_link_error(int err) noexcept {
    stats_.link_errno = err;
    if (err != 0) stats_.last_errno = err;
  }

 private:
  explicit SimBus(SimBusOptions o) : opts_(std::move(o)) {}
  struct Peer {
    std::string file;
    sockaddr_in addr{};
  };
  struct Pending {
    CanFrame frame;
    RxMeta meta;
  };
  void rescan_if_changed() noexcept;
  void rescan() noexcept;
  void drain_socket() noexcept;
  bool next_loss() noexcept;

  SimBusOptions opts_;
  int sock_ = -1;
  std::string dir_, self_file_, self_path_;
  std::vector<Peer> peers_;
  std::int64_t dir_mtime_ns_ = -1;
  std::uint32_t sender_id_ = 0;
  std::uint64_t tx_seq_ = 0;
  std::uint64_t rng_ = 1;
  std::vector<std::uint8_t> txbuf_, rxbuf_;
  std::vector<Pending> ring_;
  std::size_t ring_head_ = 0, ring_size_ = 0;
  std::vector<std::pair<std::uint32_t, std::uint64_t>> next_seq_;  // sender -> expected seq
  BusStats stats_;
};

}  // namespace anim::transports::can
