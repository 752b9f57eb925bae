// SocketCAN without AF_CAN: open() must fail clearly here; the I/O logic is exercised through
// adopt() on a SOCK_SEQPACKET socketpair that carries kernel-layout can_frame records.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "transports/can/socketcan_bus.hpp"

using namespace anim::transports::can;

// What the kernel answers on a CAN_RAW socket whose adapter vanished (ENODEV, ENETDOWN) cannot
// be produced here without AF_CAN and CAP_NET_ADMIN. This binary's own send() stands in for
// libc's (a definition in the executable wins over the shared library's) and fails with
// g_send_errno while it is set; otherwise it does what send() does.
static std::atomic<int> g_send_errno{0};
extern "C" ssize_t send(int fd, const void* buf, size_t n, int flags) {
  if (const int e = g_send_errno.load(); e != 0) {
    errno = e;
    return -1;
  }
  return ::sendto(fd, buf, n, flags, nullptr, 0);
}

namespace {
CanFrame cmd(std::uint32_t id, std::uint8_t v) {
  CanFrame f;
  f.id = id;
  f.len = 8;
  f.data[0] = v;
  return f;
}
bool have_af_can() {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return false;
  ::close(s);
  return true;
}
}  // namespace

TEST(SocketCan, OpenFailsWithClearMessageWithoutAfCan) {
  if (have_af_can()) GTEST_SKIP() << "this machine has AF_CAN";
  auto b = SocketCanBus::open("can0", {});
  ASSERT_FALSE(b);
  EXPECT_EQ(b.status().code(), anim::Errc::kUnsupported);
  EXPECT_NE(b.message().find("EAFNOSUPPORT"), std::string::npos) << b.message();
  EXPECT_NE(b.message().find("sim:"), std::string::npos) << b.message();
  auto viaSpec = open_bus("socketcan:vcan0");
  EXPECT_FALSE(viaSpec);
  EXPECT_FALSE(open_bus("socketcan:vcan0?fd=2"));
}

TEST(SocketCan, KernelFrameLayout) {
  alignas(8) unsigned char buf[72];
  CanFrame f = cmd(0x123, 0xAB);
  ASSERT_EQ(to_kernel_frame(f, buf), 16u);
  can_frame k;
  std::memcpy(&k, buf, 16);
  EXPECT_EQ(k.can_id, 0x123u);
  EXPECT_EQ(k.len, 8);
  EXPECT_EQ(k.data[0], 0xAB);
  CanFrame fd;
  fd.id = 0x1234567 | kEffFlag;
  fd.fd = true;
  fd.fd_flags = kFdBrs;
  fd.len = 64;
  fd.data[63] = 0x5A;
  ASSERT_EQ(to_kernel_frame(fd, buf), 72u);
  CanFrame back;
  ASSERT_TRUE(from_kernel_frame(buf, 72, &back));
  EXPECT_EQ(back, fd);
  EXPECT_FALSE(from_kernel_frame(buf, 20, &back));
  // The kernel marks received FD frames with CANFD_FDF (seen on vcan under qemu, Linux 6.1).
  canfd_frame kfd;
  std::memcpy(&kfd, buf, sizeof kfd);
  kfd.flags |= 0x04;
  std::memcpy(buf, &kfd, sizeof kfd);
  ASSERT_TRUE(from_kernel_frame(buf, 72, &back));
  EXPECT_EQ(back.fd_flags, kFdBrs);
}

TEST(SocketCan, SendReceiveThroughFakeSocket) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  auto bus = SocketCanBus::adopt(sv[0], "can0", {});
  EXPECT_EQ(bus->send(cmd(1, 7)), 1u);
  can_frame k{};
  ASSERT_EQ(::recv(sv[1], &k, sizeof k, 0), 16);
  EXPECT_EQ(k.can_id, 1u);
  EXPECT_EQ(k.data[0], 7);
  // A frame from the "bus".
  can_frame in{};
  in.can_id = 0x000;
  in.len = 6;
  in.data[0] = 3;
  ASSERT_EQ(::send(sv[1], &in, sizeof in, 0), 16);
  CanFrame got;
  ASSERT_TRUE(bus->wait(std::chrono::milliseconds(100)));
  ASSERT_TRUE(bus->receive(got, nullptr));
  EXPECT_EQ(got.len, 6);
  EXPECT_EQ(got.data[0], 3);
  EXPECT_FALSE(bus->receive(got, nullptr));
  // FD frames are refused unless enabled.
  CanFrame fd = cmd(2, 1);
  fd.fd = true;
  EXPECT_EQ(bus->send(fd), 0u);
  EXPECT_EQ(bus->stats().tx_dropped, 1u);
  ::close(sv[1]);
}

TEST(SocketCan, BlockedWritesKeepOnlyLatestPerId) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  int small = 1;
  ::setsockopt(sv[0], SOL_SOCKET, SO_SNDBUF, &small, sizeof small);
  auto bus = SocketCanBus::adopt(sv[0], "can0", {});
  // Fill the socket until writes block (the stand-in for ENOBUFS on a full qdisc).
  std::size_t accepted = 0;
  for (int round = 0; round < 10000 && bus->pending() == 0; ++round)
    accepted += bus->send(cmd(1, 0));
  ASSERT_GT(bus->pending(), 0u) << "socketpair never filled";
  // While blocked, 50 rounds of commands to 3 motors must collapse into 3 queued frames.
  for (std::uint8_t r = 1; r <= 50; ++r)
    for (std::uint32_t id = 1; id <= 3; ++id) bus->send(cmd(id, r));
  EXPECT_EQ(bus->pending(), 3u);
  EXPECT_GE(bus->stats().tx_coalesced, 147u);
  // Drain the peer, then flush: exactly the latest command per id goes out, in queue order.
  can_frame k{};
  std::size_t drained = 0;
  while (::recv(sv[1], &k, sizeof k, MSG_DONTWAIT) == 16) ++drained;
  EXPECT_EQ(drained, accepted);
  bus->flush();
  EXPECT_EQ(bus->pending(), 0u);
  for (std::uint32_t id = 1; id <= 3; ++id) {
    ASSERT_EQ(::recv(sv[1], &k, sizeof k, MSG_DONTWAIT), 16);
    EXPECT_EQ(k.can_id, id);
    EXPECT_EQ(k.data[0], 50) << "stale command for id " << id;
  }
  EXPECT_LT(::recv(sv[1], &k, sizeof k, MSG_DONTWAIT), 0);
  ::close(sv[1]);
}

TEST(SocketCan, ErrorFramesDriveBusState) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  auto bus = SocketCanBus::adopt(sv[0], "can0", {});
  auto inject = [&](std::uint32_t cls, std::uint8_t d1) {
    can_frame e{};
    e.can_id = CAN_ERR_FLAG | cls;
    e.len = 8;
    e.data[1] = d1;
    e.data[6] = 130;
    e.data[7] = 5;
    ASSERT_EQ(::send(sv[1], &e, sizeof e, 0), 16);
    CanFrame got;
    ASSERT_TRUE(bus->receive(got, nullptr));
    EXPECT_TRUE(got.error());
  };
  inject(0x004, 0x08);  // CAN_ERR_CRTL, TX warning
  EXPECT_EQ(bus->state(), BusState::kWarning);
  inject(0x004 | 0x200, 0x20);  // TX passive + counters
  EXPECT_EQ(bus->state(), BusState::kPassive);
  bus->send(cmd(9, 1));
  inject(0x040, 0);  // bus-off
  EXPECT_EQ(bus->state(), BusState::kBusOff);
  EXPECT_TRUE(bus->stats().bus_off);
  EXPECT_EQ(bus->stats().bus_off_events, 1u);
  EXPECT_EQ(bus->stats().state, "bus-off");
  inject(0x100, 0);  // restarted
  EXPECT_EQ(bus->state(), BusState::kActive);
  EXPECT_EQ(bus->stats().error_frames, 4u);
  ::close(sv[1]);
}

TEST(CanError, DescribeNamesTheProblem) {
  CanFrame f;
  f.id = kErrFlag | 0x004 | 0x200;
  f.len = 8;
  f.data[1] = 0x20;
  f.data[6] = 128;
  f.data[7] = 3;
  CanErrorInfo e;
  ASSERT_TRUE(decode_error_frame(f, &e));
  EXPECT_EQ(describe(e), "controller: tx-passive tec=128 rec=3");
  EXPECT_FALSE(decode_error_frame(CanFrame{}, &e));
}

// A USB-CAN adapter that re-enumerates leaves the socket bound to an interface that no longer
// exists: every write fails with ENODEV. That used to be counted as a drop only, so nothing
// above the bus could tell a dead link from a busy one.
TEST(SocketCan, VanishedInterfaceIsReportedAsALostLink) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  auto bus = SocketCanBus::adopt(sv[0], "can0", {});
  EXPECT_EQ(bus->send(cmd(1, 1)), 1u);
  EXPECT_EQ(bus->link_error(), 0);

  g_send_errno = ENOBUFS;  // a full queue is not a lost link
  EXPECT_EQ(bus->send(cmd(1, 2)), 0u);
  EXPECT_EQ(bus->pending(), 1u);
  EXPECT_EQ(bus->link_error(), 0);

  for (int e : {ENODEV, ENETDOWN, ENXIO}) {
    g_send_errno = e;
    EXPECT_EQ(bus->send(cmd(2, 3)), 0u);
    EXPECT_EQ(bus->link_error(), e) << std::strerror(e);
    EXPECT_EQ(bus->stats().link_errno, e);
    EXPECT_EQ(bus->pending(), 0u) << "frames for a missing interface must not pile up";
  }
  EXPECT_EQ(bus->stats().tx_dropped, 4u);  // the queued frame and 3 new ones
  EXPECT_NE(describe_link_error(ENODEV).find("ENODEV"), std::string::npos);

  // `ip link set up` again: the next write that goes through clears it.
  g_send_errno = 0;
  EXPECT_EQ(bus->send(cmd(1, 4)), 1u);
  EXPECT_EQ(bus->link_error(), 0);
  ::close(sv[1]);
}
