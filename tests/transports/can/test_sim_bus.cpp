#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "transports/can/sim_bus.hpp"

using namespace anim::transports::can;
using namespace std::chrono_literals;

namespace {
std::string test_dir() {
  const auto d =
      std::filesystem::temp_directory_path() / ("anim_simbus_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}
std::unique_ptr<SimBus> open_member(const std::string& dir, const std::string& name,
                                    double loss = 0, std::int64_t latency_ns = 0) {
  SimBusOptions o;
  o.name = name;
  o.dir = dir;
  o.loss = loss;
  o.latency_ns = latency_ns;
  auto b = SimBus::open(o);
  EXPECT_TRUE(b) << b.message();
  return std::move(*b);
}
CanFrame frame(std::uint32_t i) {
  CanFrame f;
  f.id = i & 0x7FF;
  f.len = 4;
  f.data[0] = static_cast<std::uint8_t>(i);
  f.data[1] = static_cast<std::uint8_t>(i >> 8);
  f.data[2] = static_cast<std::uint8_t>(i >> 16);
  return f;
}
std::uint32_t index_of(const CanFrame& f) {
  return f.data[0] | (f.data[1] << 8) | (f.data[2] << 16);
}

// Receives up to n frames, waiting at most ~2 s in total.
std::vector<CanFrame> collect(SimBus& b, std::size_t n) {
  std::vector<CanFrame> out;
  for (int spins = 0; out.size() < n && spins < 2000; ++spins) {
    CanFrame f;
    while (out.size() < n && b.receive(f, nullptr)) out.push_back(f);
    if (out.size() < n) b.wait(1ms);
  }
  return out;
}
}  // namespace

TEST(SimBus, EveryOtherMemberGetsEveryFrameInOrder) {
  const auto dir = test_dir();
  auto a = open_member(dir, "t1");
  auto b = open_member(dir, "t1");
  auto c = open_member(dir, "t1");
  auto other = open_member(dir, "t2");  // a different bus hears nothing
  EXPECT_EQ(a->peer_count(), 2u);
  std::vector<CanFrame> batch;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    batch.push_back(frame(i));
    if (batch.size() == 29) {
      ASSERT_EQ(a->send(batch), 29u);
      batch.clear();
    }
  }
  a->send(batch);
  for (SimBus* r : {b.get(), c.get()}) {
    auto got = collect(*r, 1000);
    ASSERT_EQ(got.size(), 1000u);
    for (std::uint32_t i = 0; i < 1000; ++i) ASSERT_EQ(index_of(got[i]), i);
    EXPECT_EQ(r->stats().rx_gaps, 0u);
  }
  CanFrame f;
  EXPECT_FALSE(a->receive(f, nullptr)) << "own frames must not come back";
  EXPECT_FALSE(other->receive(f, nullptr));
  std::filesystem::remove_all(dir);
}

TEST(SimBus, SeveralProcessesShareOneBus) {
  const auto dir = test_dir();
  auto rx = open_member(dir, "multi");
  constexpr int kChildren = 3, kFrames = 200;
  std::vector<pid_t> pids;
  for (int c = 0; c < kChildren; ++c) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      SimBusOptions o;
      o.name = "multi";
      o.dir = dir;
      auto b = SimBus::open(o);
      if (!b) ::_exit(2);
      for (int i = 0; i < kFrames; ++i) {
        CanFrame f = frame(static_cast<std::uint32_t>(i));
        f.id = static_cast<std::uint32_t>(0x100 + c);
        (*b)->send(f);
      }
      b->reset();
      ::_exit(0);
    }
    pids.push_back(pid);
  }
  for (pid_t p : pids) {
    int st = 0;
    ::waitpid(p, &st, 0);
    ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  }
  auto got = collect(*rx, kChildren * kFrames);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kChildren * kFrames));
  std::array<std::uint32_t, kChildren> next{};
  for (const auto& f : got) {
    const auto c = f.id - 0x100;
    ASSERT_LT(c, static_cast<std::uint32_t>(kChildren));
    EXPECT_EQ(index_of(f), next[c]) << "order from sender " << c;
    ++next[c];
  }
  std::filesystem::remove_all(dir);
}

TEST(SimBus, InjectedLossIsSeededAndCounted) {
  const auto dir = test_dir();
  auto a = open_member(dir, "lossy", 0.2);
  auto b = open_member(dir, "lossy");
  std::vector<CanFrame> batch;
  for (std::uint32_t i = 0; i < 2000; ++i) batch.push_back(frame(i));
  for (std::size_t i = 0; i < batch.size(); i += 50) a->send(std::span(batch).subspan(i, 50));
  auto got = collect(*b, 2000);  // times out at the end: fewer arrive
  const double delivered = static_cast<double>(got.size()) / 2000.0;
  EXPECT_NEAR(delivered, 0.8, 0.04);
  // Holes in the sender's sequence are detected (all but losses after the last survivor).
  EXPECT_LE(b->stats().rx_gaps, 2000u - got.size());
  EXPECT_GE(b->stats().rx_gaps + 20, 2000u - got.size());
  EXPECT_EQ(a->stats().tx_dropped, 2000u - got.size());
  // Order still holds among the survivors.
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_LT(index_of(got[i - 1]), index_of(got[i]));
  std::filesystem::remove_all(dir);
}

TEST(SimBus, InjectedLatencyDelaysDelivery) {
  const auto dir = test_dir();
  auto a = open_member(dir, "slow");
  auto b = open_member(dir, "slow", 0.0, 20'000'000);  // 20 ms at the receiver
  a->send(frame(1));
  CanFrame f;
  RxMeta m;
  EXPECT_FALSE(b->receive(f, &m)) << "delivered before the latency elapsed";
  auto got = collect(*b, 1);
  ASSERT_EQ(got.size(), 1u);
  std::filesystem::remove_all(dir);
}

TEST(SimBus, StaleMembersAreDropped) {
  const auto dir = test_dir();
  auto a = open_member(dir, "stale");
  {
    auto b = open_member(dir, "stale");
    EXPECT_EQ(a->peer_count(), 1u);
  }
  EXPECT_EQ(a->peer_count(), 0u);
  // A registration left by a crashed process (dead pid) is removed on the next rescan.
  const std::string ghost = dir + "/stale/2147483646-0-40000.member";
  {
    std::FILE* g = std::fopen(ghost.c_str(), "w");
    ASSERT_NE(g, nullptr);
    std::fclose(g);
  }
  EXPECT_EQ(a->peer_count(), 0u);
  EXPECT_FALSE(std::filesystem::exists(ghost));
  std::filesystem::remove_all(dir);
}

TEST(SimBus, SpecParsing) {
  auto o = parse_sim_spec("robot?loss=0.25&latency_us=500&seed=7");
  ASSERT_TRUE(o) << o.message();
  EXPECT_EQ(o->name, "robot");
  EXPECT_DOUBLE_EQ(o->loss, 0.25);
  EXPECT_EQ(o->latency_ns, 500'000);
  EXPECT_EQ(o->seed, 7u);
  EXPECT_FALSE(parse_sim_spec("bad/name"));
  EXPECT_FALSE(parse_sim_spec("robot?loss=2"));
  EXPECT_FALSE(parse_sim_spec("robot?colour=red"));
  EXPECT_FALSE(parse_sim_spec(""));
}
