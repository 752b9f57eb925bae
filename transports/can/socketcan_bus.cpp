#include "transports/can/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace anim::transports::can {

static_assert(sizeof(can_frame) == 16 && sizeof(canfd_frame) == 72);
static_assert(kEffFlag == CAN_EFF_FLAG && kRtrFlag == CAN_RTR_FLAG && kErrFlag == CAN_ERR_FLAG);

std::size_t to_kernel_frame(const CanFrame& f, void* buf72) {
  if (f.fd) {
    canfd_frame k{};
    k.can_id = f.id;
    k.len = f.len > 64 ? 64 : f.len;
    k.flags = f.fd_flags;
    std::memcpy(k.data, f.data.data(), k.len);
    std::memcpy(buf72, &k, sizeof k);
    return CANFD_MTU;
  }
  can_frame k{};
  k.can_id = f.id;
  k.len = f.len > 8 ? 8 : f.len;
  std::memcpy(k.data, f.data.data(), k.len);
  std::memcpy(buf72, &k, sizeof k);
  return CAN_MTU;
}

bool from_kernel_frame(const void* buf, std::size_t n, CanFrame* out) {
  CanFrame f;
  if (n == CANFD_MTU) {
    canfd_frame k;
    std::memcpy(&k, buf, sizeof k);
    f.id = k.can_id;
    f.fd = true;
    f.fd_flags = static_cast<std::uint8_t>(k.flags & (kFdBrs | kFdEsi));
    f.len = k.len > 64 ? 64 : k.len;
    std::memcpy(f.data.data(), k.data, f.len);
  } else if (n == CAN_MTU) {
    can_frame k;
    std::memcpy(&k, buf, sizeof k);
    f.id = k.can_id;
    f.len = k.len > 8 ? 8 : k.len;
    std::memcpy(f.data.data(), k.data, f.len);
  } else {
    return false;
  }
  *out = f;
  return true;
}

SocketCanBus::SocketCanBus(int fd, std::string iface, const BusOptions& opts)
    : fd_(fd), iface_(std::move(iface)), opts_(opts), pending_(opts.tx_pending_slots) {
  stats_.state = to_string(state_);
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<SocketCanBus> SocketCanBus::adopt(int fd, std::string iface,
                                                  const BusOptions& opts) {
  return std::unique_ptr<SocketCanBus>(new SocketCanBus(fd, std::move(iface), opts));
}

Result<std::unique_ptr<SocketCanBus>> SocketCanBus::open(const std::string& iface,
                                                         const BusOptions& opts) {
  if (iface.empty() || iface.size() >= IFNAMSIZ)
    return error(Errc::kInvalidArgument, "SocketCAN interface name '" + iface + "' is invalid");
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT)
      return error(Errc::kUnsupported,
                   "SocketCAN is not available on this machine (socket(AF_CAN) failed with "
                   "EAFNOSUPPORT: the kernel has no CAN support or the can/can_raw modules are "
                   "not loaded - try `modprobe can_raw`, or use the simulated bus `sim:NAME`)");
    return error(Errc::kIoError, std::string("SocketCAN socket(): ") + std::strerror(e));
  }
  auto fail = [&](const std::string& what) {
    const int e = errno;
    ::close(s);
    return error(Errc::kIoError, "SocketCAN " + iface + ": " + what + ": " + std::strerror(e));
  };
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, iface.c_str(), iface.size() + 1);
  if (::ioctl(s, SIOCGIFINDEX, &ifr) != 0)
    return fail("no such interface (is it up? `ip link show " + iface + "`)");
  // ifr_ifindex and ifr_mtu share a union: keep the index before SIOCGIFMTU overwrites it
  // (found by the qemu vcan test: bind() failed with ENODEV for CAN FD).
  const int ifindex = ifr.ifr_ifindex;
  if (opts.fd_frames) {
    const int on = 1;
    if (::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0)
      return fail("CAN FD not supported by this kernel (CAN_RAW_FD_FRAMES)");
    if (::ioctl(s, SIOCGIFMTU, &ifr) == 0 && ifr.ifr_mtu != CANFD_MTU) {
      ::close(s);
      return error(Errc::kUnsupported, "SocketCAN " + iface +
                                           ": interface is not CAN FD capable (MTU " +
                                           std::to_string(ifr.ifr_mtu) + ", need 72)");
    }
  }
  if (opts.receive_errors) {
    const can_err_mask_t mask = default_error_mask();
    if (::setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) != 0)
      return fail("setsockopt(CAN_RAW_ERR_FILTER)");
  }
  if (opts.receive_own) {
    const int on = 1;
    ::setsockopt(s, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on);
  }
  // A small send buffer keeps the queue of stale motion commands short (conventions §1.8).
  const int sndbuf = 0;  // the kernel rounds this up to its minimum
  ::setsockopt(s, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return fail("bind");
  return std::unique_ptr<SocketCanBus>(new SocketCanBus(s, iface, opts));
}

SocketCanBus::Write SocketCanBus::write_one(const CanFrame& f) noexcept {
  if (f.fd && !opts_.fd_frames) {
    ++stats_.tx_dropped;
    stats_.last_errno = EINVAL;
    return Write::kFailed;
  }
  alignas(8) unsigned char buf[CANFD_MTU];
  const std::size_t n = to_kernel_frame(f, buf);
  const ssize_t r = ::send(fd_, buf, n, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (r == static_cast<ssize_t>(n)) {
    ++stats_.tx_frames;
    stats_.link_errno = 0;  // an interface brought back up carries frames again
    return Write::kOk;
  }
  const int e = r < 0 ? errno : EIO;
  stats_.last_errno = e;
  if (e == ENOBUFS || e == EAGAIN) return Write::kBlocked;
  // Counting these as drops alone hid a vanished adapter: the daemon kept reporting motors on
  // while nothing reached them. link_error() lets the sink report the link as lost.
  if (link_gone(e)) stats_.link_errno = e;
  ++stats_.tx_dropped;
  return Write::kFailed;
}

void SocketCanBus::enqueue(const CanFrame& f) noexcept {
  switch (pending_.push(f)) {
    case LatestWinsQueue::Push::kAppended:
      break;
    case LatestWinsQueue::Push::kReplaced:
      ++stats_.tx_coalesced;
      break;
    case LatestWinsQueue::Push::kFull:
      ++stats_.tx_dropped;
      break;
  }
}

void SocketCanBus::flush() noexcept {
  while (!pending_.empty()) {
    const Write w = write_one(pending_.front());
    if (w == Write::kBlocked) return;
    pending_.pop();  // sent, or failed hard (counted): either way it leaves the queue
  }
}

std::size_t SocketCanBus::send(std::span<const CanFrame> frames) noexcept {
  flush();
  std::size_t sent = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!pending_.empty()) {
      enqueue(frames[i]);  // keep per-id order: behind (or replacing) what is already queued
      continue;
    }
    const Write w = write_one(frames[i]);
    if (w == Write::kOk)
      ++sent;
    else if (w == Write::kBlocked)
      enqueue(frames[i]);
  }
  return sent;
}

bool SocketCanBus::receive(CanFrame& out, RxMeta* meta) noexcept {
  for (;;) {
    alignas(8) unsigned char buf[CANFD_MTU];
    std::memset(buf, 0, sizeof buf);  // a 16-byte read must not leave stale FD bytes
    const ssize_t r = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (r <= 0) return false;
    CanFrame f;
    if (!from_kernel_frame(buf, static_cast<std::size_t>(r), &f)) continue;
    if (meta != nullptr) {
      meta->t_wall_ns = now_wall_ns();
      meta->t_mono_ns = now_mono_ns();
      meta->t_sent_mono_ns = 0;
    }
    if (f.error()) {
      ++stats_.error_frames;
      CanErrorInfo e;
      decode_error_frame(f, &e);
      const BusState ns = next_state(state_, e);
      if (ns == BusState::kBusOff && state_ != BusState::kBusOff) ++stats_.bus_off_events;
      state_ = ns;
      stats_.bus_off = state_ == BusState::kBusOff;
      stats_.state = to_string(state_);
      // After bus-off the queued commands are stale: drop them (conventions §1.8).
      if (state_ == BusState::kBusOff) {
        stats_.tx_dropped += pending_.size();
        pending_.clear();
      }
    } else {
      ++stats_.rx_frames;
    }
    out = f;
    return true;
  }
}

bool SocketCanBus::wait(std::chrono::microseconds timeout) noexcept {
  pollfd pfd{fd_, POLLIN, 0};
  const auto ns = timeout.count() * 1000;
  timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  return ::ppoll(&pfd, 1, &ts, nullptr) > 0;
}

BusStats SocketCanBus::stats() const {
  BusStats s = stats_;
  return s;
}

}  // namespace anim::transports::can
