// The status topic's hand-over: messages built on their own thread, taken by the tick without
// waiting.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "runtime/stream/periodic_builder.hpp"

using namespace anim::stream;
using namespace std::chrono_literals;

namespace {
bool take_within(PeriodicBuilder& b, std::string& out, std::chrono::milliseconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (b.try_take(out)) return true;
    std::this_thread::sleep_for(1ms);
  }
  return false;
}
}  // namespace

TEST(PeriodicBuilder, BuildsAtOnceThenEveryPeriodAndHandsOverTheNewest) {
  std::atomic<std::int64_t> period{30'000'000};
  std::atomic<int> n{0};
  PeriodicBuilder b([&](std::string& out) { out = "message " + std::to_string(++n); }, period);
  std::string got;
  EXPECT_FALSE(b.try_take(got)) << "nothing before start";
  b.start();
  ASSERT_TRUE(take_within(b, got, 1000ms));
  EXPECT_EQ(got, "message 1");
  EXPECT_FALSE(b.try_take(got)) << "a message is taken once";
  // Not taken for several periods: the box keeps only the newest.
  std::this_thread::sleep_for(200ms);
  ASSERT_TRUE(b.try_take(got));
  const int built = n.load();
  EXPECT_GE(built, 4);
  EXPECT_TRUE(got == "message " + std::to_string(built) ||
              got == "message " + std::to_string(built - 1))
      << got << " of " << built;
  b.stop();
  const int after_stop = n.load();
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(n.load(), after_stop) << "no builds after stop()";
}

TEST(PeriodicBuilder, AFailedBuildIsSkippedAndCounted) {
  std::atomic<std::int64_t> period{10'000'000};
  std::atomic<int> n{0};
  PeriodicBuilder b(
      [&](std::string& out) {
        if (++n == 1) throw std::runtime_error("first build fails");
        out = "ok";
      },
      period);
  b.start();
  std::string got;
  ASSERT_TRUE(take_within(b, got, 1000ms));
  EXPECT_EQ(got, "ok");
  EXPECT_EQ(b.build_errors(), 1u);
  b.stop();
}

// The reader side as the tick uses it, against a builder that keeps the box busy: every take is
// a whole message (never torn), and each is newer than the one before.
TEST(PeriodicBuilder, ConcurrentTakesSeeWholeIncreasingMessages) {
  std::atomic<std::int64_t> period{0};  // as fast as allowed (kMinPeriod)
  std::atomic<long> n{0};
  PeriodicBuilder b(
      [&](std::string& out) {
        const long k = ++n;
        out.assign(static_cast<std::size_t>(100 + k % 50), static_cast<char>('a' + k % 26));
        out += ":" + std::to_string(k);
      },
      period);
  b.start();
  long last = 0;
  int taken = 0;
  std::string got;
  const auto until = std::chrono::steady_clock::now() + 300ms;
  while (std::chrono::steady_clock::now() < until) {
    if (!b.try_take(got)) continue;
    const auto colon = got.find(':');
    ASSERT_NE(colon, std::string::npos);
    const long k = std::stol(got.substr(colon + 1));
    ASSERT_EQ(colon, static_cast<std::size_t>(100 + k % 50));
    for (std::size_t i = 0; i < colon; ++i) ASSERT_EQ(got[i], static_cast<char>('a' + k % 26));
    EXPECT_GT(k, last);
    last = k;
    ++taken;
  }
  b.stop();
  EXPECT_GT(taken, 5);
}
