#include <gtest/gtest.h>

#include "runtime/stream/timeline.hpp"

using anim::stream::Timeline;

TEST(Timeline, IdleFillsAnEmptyTimeline) {
  Timeline t("respond", 90);
  const auto segs = t.covering(0, 100);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_TRUE(segs[0].idle);
  EXPECT_EQ(segs[0].text, "respond");
  EXPECT_FALSE(segs[0].end.has_value());
}

TEST(Timeline, SayNowCutsAtTheCommitBoundary) {
  Timeline t("respond", 90);
  t.covering(0, 10);
  const auto& s = t.say_now("walk", 60, 40);
  EXPECT_EQ(s.start, 40);
  EXPECT_EQ(*s.end, 100);
  const auto segs = t.covering(0, 200);
  ASSERT_EQ(segs.size(), 3u);
  EXPECT_EQ(*segs[0].end, 40);  // idle truncated where "walk" begins
  EXPECT_EQ(segs[1].text, "walk");
  EXPECT_TRUE(segs[2].idle);  // bounded walk falls back to idle
  EXPECT_EQ(segs[2].start, 100);
}

TEST(Timeline, QueueAppendsAfterBoundedAndClosesOpenSegments) {
  Timeline t("respond", 90);
  t.say_now("walk", std::nullopt, 10);     // open-ended
  const auto& q = t.queue("bow", 30, 20);  // open walk keeps playing 90 frames
  EXPECT_EQ(q.start, 100);
  const auto& q2 = t.queue("kick", 15, 20);
  EXPECT_EQ(q2.start, 130);
  // Queue onto idle starts at once.
  Timeline u("respond", 90);
  u.covering(0, 5);
  EXPECT_EQ(u.queue("run", 30, 12).start, 12);
}

TEST(Timeline, StopReturnsToIdleAndClearsTheQueue) {
  Timeline t("respond", 90);
  t.say_now("walk", 100, 0);
  t.queue("run", 50, 0);
  const auto& s = t.stop(30);
  EXPECT_TRUE(s.idle);
  EXPECT_EQ(s.start, 30);
  const auto segs = t.covering(30, 500);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_TRUE(segs[0].idle);
}

TEST(Timeline, ExplicitIdsAreKeptAndPruneBoundsMemory) {
  Timeline t("respond", 90);
  const uint64_t id = t.allocate_id();
  EXPECT_EQ(t.say_now("walk", 10, 0, id).id, id);
  for (int i = 1; i < 100; ++i) t.say_now("walk", 10, i * 10);
  EXPECT_GE(t.segments().size(), 100u);
  t.prune(995);
  EXPECT_LE(t.segments().size(), 3u);
  EXPECT_NE(t.at(995), nullptr);
}

// A cycle's window that reaches past a bounded segment's end appends the automatic idle after
// it. A queue applied before that idle has begun must follow the bounded segment, not cut it
// short at the commit boundary (the segment spans its seconds x fps frames, docs/protocol.md).
TEST(Timeline, QueueAfterABoundedSegmentWaitsForItsEndEvenOnceIdleFollows) {
  Timeline t("respond", 90);
  t.say_now("walk", 60, 10);  // frames [10, 70), after the idle it cut at 10
  const auto filled = t.covering(0, 100);
  ASSERT_EQ(filled.size(), 3u);
  ASSERT_TRUE(filled[2].idle);  // the automatic idle from 70 on
  const uint64_t idle_id = filled[2].id;
  const auto& q = t.queue("bow", 30, 40);
  EXPECT_EQ(q.start, 70);
  EXPECT_EQ(*q.end, 100);
  const auto segs = t.covering(10, 200);
  ASSERT_EQ(segs.size(), 3u);
  EXPECT_EQ(segs[0].text, "walk");
  EXPECT_EQ(*segs[0].end, 70) << "the bounded segment keeps its length";
  EXPECT_EQ(segs[1].text, "bow");
  EXPECT_TRUE(segs[2].idle);
  EXPECT_NE(segs[2].id, idle_id) << "the idle that never played is replaced, not resumed";
  // Once the idle has begun, queueing starts at once (at the boundary).
  Timeline u("respond", 90);
  u.say_now("walk", 60, 10);
  u.covering(0, 100);
  EXPECT_EQ(u.queue("bow", 30, 80).start, 80);
}
