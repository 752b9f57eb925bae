#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>
#include <zmq_addon.hpp>

#include "transports/zmq/command_server.hpp"
#include "transports/zmq/pub_socket.hpp"

using namespace anim::zmqt;

TEST(CommandServer, RepliesToReqAndDealerAndRejectsBadFraming) {
  zmq::context_t ctx(1);
  CommandServerParams p;
  p.endpoint = "tcp://127.0.0.1:*";
  auto srv = CommandServer::bind(ctx, p);
  ASSERT_TRUE(srv) << srv.message();
  const std::string ep = (*srv)->endpoint();
  std::atomic<bool> stop{false};
  std::thread t([&] {
    while (!stop)
      (*srv)->poll_once(
          20, [](std::string_view r) { return "echo:" + std::string(r); },
          [](const std::string& w) { return "framing:" + w; });
  });
  auto r = request(ctx, ep, "hello", 2000);
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(*r, "echo:hello");
  // DEALER without delimiter, and a two-part payload (framing error).
  zmq::socket_t d(ctx, zmq::socket_type::dealer);
  d.set(zmq::sockopt::linger, 0);
  d.set(zmq::sockopt::rcvtimeo, 2000);
  d.connect(ep);
  d.send(zmq::str_buffer("x"), zmq::send_flags::none);
  zmq::message_t m;
  ASSERT_TRUE(d.recv(m));
  EXPECT_EQ(m.to_string(), "echo:x");
  d.send(zmq::str_buffer("a"), zmq::send_flags::sndmore);
  d.send(zmq::str_buffer("b"), zmq::send_flags::none);
  ASSERT_TRUE(d.recv(m));
  EXPECT_EQ(m.to_string().rfind("framing:", 0), 0u);
  stop = true;
  t.join();
}

TEST(CommandServer, ClientTimesOutWithoutServer) {
  zmq::context_t ctx(1);
  auto r = request(ctx, "tcp://127.0.0.1:1", "x", 200);
  EXPECT_FALSE(r);
}

TEST(PubSocket, PublishesMultipartAndNeverBlocks) {
  zmq::context_t ctx(1);
  PubParams p;
  p.endpoint = "tcp://127.0.0.1:*";
  p.sndhwm = 2;
  auto pub = PubSocket::bind(ctx, p);
  ASSERT_TRUE(pub) << pub.message();
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "pose");
  sub.set(zmq::sockopt::rcvtimeo, 100);
  sub.connect((*pub)->endpoint());
  std::vector<zmq::message_t> parts;
  for (int i = 0; i < 100 && parts.empty(); ++i) {
    (*pub)->send("pose", "payload");
    (*pub)->send("other", "x");
    (void)zmq::recv_multipart(sub, std::back_inserter(parts));
  }
  ASSERT_EQ(parts.size(), 2u);
  EXPECT_EQ(parts[0].to_string(), "pose");
  EXPECT_EQ(parts[1].to_string(), "payload");
  // A subscriber that never reads: sends keep returning at once.
  for (int i = 0; i < 100000; ++i) (*pub)->send("pose", std::string(1000, 'x'));
  EXPECT_GT((*pub)->sent() + (*pub)->dropped(), 100000u);
}

// send() only queues into the socket's outbox (a ring of bytes the sender thread drains): every
// message must come out whole and in order across many wraps of a small ring, and one that can
// never fit is refused, not truncated.
TEST(PubSocket, OutboxDeliversEveryMessageInOrderAcrossWraps) {
  zmq::context_t ctx(1);
  PubParams p;
  p.endpoint = "tcp://127.0.0.1:*";
  p.sndhwm = 100000;
  p.outbox_bytes = 4096;  // a record of up to ~1 KiB: the ring wraps every few messages
  auto pub = PubSocket::bind(ctx, p);
  ASSERT_TRUE(pub) << pub.message();
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "t");
  sub.set(zmq::sockopt::rcvtimeo, 2000);
  sub.set(zmq::sockopt::rcvhwm, 100000);
  sub.connect((*pub)->endpoint());
  // The subscription reaches the socket asynchronously: probe until one arrives.
  std::vector<zmq::message_t> parts;
  for (int i = 0; i < 200 && parts.empty(); ++i) {
    (*pub)->send("t0", "probe");
    sub.set(zmq::sockopt::rcvtimeo, 20);
    (void)zmq::recv_multipart(sub, std::back_inserter(parts));
  }
  ASSERT_FALSE(parts.empty()) << "no subscription";
  sub.set(zmq::sockopt::rcvtimeo, 2000);
  for (;;) {  // drain the other probes
    parts.clear();
    sub.set(zmq::sockopt::rcvtimeo, 100);
    if (!zmq::recv_multipart(sub, std::back_inserter(parts))) break;
  }
  sub.set(zmq::sockopt::rcvtimeo, 2000);
  const auto payload = [](int i) {
    return std::string(static_cast<size_t>(1 + (i * 37) % 1000), static_cast<char>('a' + i % 26));
  };
  constexpr int kN = 300;  // ~40 wraps; small enough for the TSan job
  int refused = 0;
  for (int i = 0; i < kN; ++i) {
    const std::string topic = "t" + std::to_string(i % 7);
    // A full ring refuses: wait for the sender to drain it, then the same message again.
    while (!(*pub)->send(topic, payload(i))) {
      ++refused;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  for (int i = 0; i < kN; ++i) {
    parts.clear();
    ASSERT_TRUE(zmq::recv_multipart(sub, std::back_inserter(parts))) << "message " << i;
    ASSERT_EQ(parts.size(), 2u);
    ASSERT_EQ(parts[0].to_string(), "t" + std::to_string(i % 7)) << i;
    ASSERT_EQ(parts[1].to_string(), payload(i)) << i;
  }
  EXPECT_GT(refused, 0) << "the ring never filled: the test did not exercise a full outbox";
  EXPECT_EQ((*pub)->dropped(), static_cast<uint64_t>(refused));
  const uint64_t dropped = (*pub)->dropped();
  EXPECT_FALSE((*pub)->send("t", std::string(3000, 'x'))) << "larger than half the outbox";
  EXPECT_EQ((*pub)->dropped(), dropped + 1);
}
