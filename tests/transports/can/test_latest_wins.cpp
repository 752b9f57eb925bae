#include <gtest/gtest.h>

#include "transports/can/latest_wins.hpp"

using namespace anim::transports::can;

namespace {
CanFrame frame(std::uint32_t id, std::uint8_t v) {
  CanFrame f;
  f.id = id;
  f.len = 1;
  f.data[0] = v;
  return f;
}
}  // namespace

TEST(LatestWins, ReplacesSameIdAndKeepsOrder) {
  LatestWinsQueue q(4);
  EXPECT_EQ(q.push(frame(1, 10)), LatestWinsQueue::Push::kAppended);
  EXPECT_EQ(q.push(frame(2, 20)), LatestWinsQueue::Push::kAppended);
  EXPECT_EQ(q.push(frame(1, 11)), LatestWinsQueue::Push::kReplaced);
  EXPECT_EQ(q.size(), 2u);
  EXPECT_EQ(q.front().id, 1u);
  EXPECT_EQ(q.front().data[0], 11);  // the newest command, no stale one
  q.pop();
  EXPECT_EQ(q.front().id, 2u);
  q.pop();
  EXPECT_TRUE(q.empty());
}

TEST(LatestWins, FullQueueRejectsNewIdsButStillReplaces) {
  LatestWinsQueue q(2);
  q.push(frame(1, 1));
  q.push(frame(2, 2));
  EXPECT_EQ(q.push(frame(3, 3)), LatestWinsQueue::Push::kFull);
  EXPECT_EQ(q.push(frame(2, 9)), LatestWinsQueue::Push::kReplaced);
  q.pop();
  EXPECT_EQ(q.front().data[0], 9);
  // Wrap-around of the ring.
  q.push(frame(4, 4));
  q.pop();
  EXPECT_EQ(q.front().id, 4u);
}
