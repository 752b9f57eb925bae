// The record log's hand-over from the publisher thread: SPSC ring and the writer thread.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "runtime/core/spsc_ring.hpp"
#include "transports/can/candump_recorder.hpp"

using namespace anim::transports::can;

namespace {
struct RecorderTest : ::testing::Test {
  std::string dir;
  void SetUp() override {
    dir = (std::filesystem::temp_directory_path() / ("anim_rec_" + std::to_string(::getpid())))
              .string();
    std::filesystem::create_directories(dir);
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
};

CanFrame frame(std::uint32_t id) {
  CanFrame f;
  f.id = id;
  f.len = 2;
  f.data[0] = static_cast<std::uint8_t>(id);
  f.data[1] = 0xAB;
  return f;
}
}  // namespace

TEST(SpscRing, KeepsOrderRefusesWhenFullAndAcrossThreads) {
  anim::SpscRing<int> r(3);  // rounded up to 4
  EXPECT_EQ(r.capacity(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99)) << "full";
  int v = -1;
  EXPECT_TRUE(r.try_pop(v));
  EXPECT_EQ(v, 0);
  EXPECT_TRUE(r.try_push(4));
  for (int i = 1; i <= 4; ++i) {
    ASSERT_TRUE(r.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(r.try_pop(v)) << "empty";

  // One producer, one consumer: every item arrives once, in order.
  anim::SpscRing<long> q(64);
  constexpr long kN = 200000;
  std::thread prod([&] {
    for (long i = 0; i < kN;)
      if (q.try_push(i)) ++i;
  });
  long expect = 0, got = 0;
  while (expect < kN) {
    if (!q.try_pop(got)) continue;
    ASSERT_EQ(got, expect);
    ++expect;
  }
  prod.join();
  EXPECT_EQ(q.pushed(), static_cast<std::size_t>(kN));
  EXPECT_EQ(q.popped(), static_cast<std::size_t>(kN));
}

TEST_F(RecorderTest, WritesEveryFrameInOrderAndDrainsOnClose) {
  CandumpRecorder rec(64);
  const std::string path = dir + "/a.log";
  ASSERT_TRUE(rec.open(path, false, 0, {"can0", "can1"}).is_ok());
  std::uint64_t refused = 0;
  for (std::uint32_t i = 1; i <= 300; ++i) {
    // A producer that outruns the writer retries here; the sink's tick would drop instead.
    while (!rec.push(1'000'000'000LL * i, i % 2, frame(i))) {
      ++refused;
      std::this_thread::yield();
    }
  }
  ASSERT_TRUE(rec.close().is_ok());
  auto log = read_candump_file(path);
  ASSERT_TRUE(log) << log.message();
  ASSERT_EQ(log->size(), 300u);
  for (std::size_t k = 0; k < log->size(); ++k) {
    const auto& e = (*log)[k];
    EXPECT_EQ(e.frame.id, k + 1);
    EXPECT_EQ(e.iface, (k + 1) % 2 ? "can1" : "can0");
    EXPECT_EQ(e.t_ns, 1'000'000'000LL * static_cast<std::int64_t>(k + 1));
  }
  EXPECT_EQ(rec.state().ring_drops, refused) << "each refused push counts once";
}

TEST_F(RecorderTest, AFullRingDropsAndCountsWithoutWaiting) {
  CandumpRecorder rec(2);
  const std::string path = dir + "/full.log";
  ASSERT_TRUE(rec.open(path, false, 0, {"can0"}).is_ok());
  // Far faster than the writer formats lines (and it naps between passes): most are refused.
  constexpr int kN = 20000;
  int refused = 0;
  for (int i = 0; i < kN; ++i)
    if (!rec.push(i, 0, frame(static_cast<std::uint32_t>(1 + i % 100)))) ++refused;
  ASSERT_TRUE(rec.close().is_ok());
  EXPECT_GT(refused, 0);
  EXPECT_EQ(rec.state().ring_drops, static_cast<std::uint64_t>(refused));
  auto log = read_candump_file(path);
  ASSERT_TRUE(log) << log.message();
  EXPECT_EQ(log->size() + static_cast<std::size_t>(refused), static_cast<std::size_t>(kN))
      << "every frame is either written or counted as dropped";
}

TEST_F(RecorderTest, ReopenAfterLogrotateWritesToTheNewFile) {
  CandumpRecorder rec(64);
  const std::string path = dir + "/r.log";
  ASSERT_TRUE(rec.open(path, true, 0, {"can0"}).is_ok());
  ASSERT_TRUE(rec.push(1, 0, frame(1)));
  ASSERT_TRUE(rec.sync());
  std::filesystem::rename(path, path + ".1");  // what logrotate does
  rec.request_reopen();
  ASSERT_TRUE(rec.push(2, 0, frame(2)));
  ASSERT_TRUE(rec.sync());
  ASSERT_TRUE(rec.close().is_ok());
  auto moved = read_candump_file(path + ".1");
  auto fresh = read_candump_file(path);
  ASSERT_TRUE(moved) << moved.message();
  ASSERT_TRUE(fresh) << fresh.message();
  ASSERT_EQ(moved->size(), 1u);
  ASSERT_EQ(fresh->size(), 1u);
  EXPECT_EQ(fresh->front().frame.id, 2u);
}

TEST_F(RecorderTest, OpenErrorsAreReportedOnTheCallersThread) {
  CandumpRecorder rec;
  EXPECT_FALSE(rec.open(dir + "/no/such/dir/x.log", false, 0, {"can0"}).is_ok());
  EXPECT_FALSE(rec.is_open());
  EXPECT_TRUE(rec.close().is_ok());
}
