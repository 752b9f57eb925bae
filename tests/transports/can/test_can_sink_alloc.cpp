// CanSink::send runs once per tick on the daemon's SCHED_FIFO publisher thread: after warm-up it
// must not allocate, with the candump recording on (the frames go to the recorder's ring; its
// writer thread formats and writes them, and is counted too, since the counter sees every
// thread). Own executable: it replaces malloc (tests/support/malloc_counter.hpp).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "tests/support/malloc_counter.hpp"
#include "transports/can/can_sink.hpp"

using namespace anim::transports;
using namespace anim::transports::can;
using anim::test::AllocationCounter;
using anim::test::kMallocCounting;
using anim::test::kNoMallocCounter;

TEST(CanSinkAlloc, SendAndPollWithRecordingDoNotAllocateAfterWarmUp) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("anim_cansink_alloc_" + std::to_string(::getpid())))
                              .string();
  std::filesystem::create_directories(dir);
  std::string toml = "protocol = \"cubemars\"\ndamping_kd = 0.7\n[buses]\nmain = \"sim:x\"\n";
  constexpr int kJoints = 12;
  std::vector<std::string> names;
  for (int j = 0; j < kJoints; ++j) {
    toml += "[[joints]]\nname = \"j" + std::to_string(j) + "\"\nid = " + std::to_string(j + 1) +
            "\nkp = 30\nkd = 1\n";
    names.push_back("j" + std::to_string(j));
  }
  auto cfg = parse_robot_can_config(toml, "alloc.toml");
  ASSERT_TRUE(cfg) << cfg.message();
  const std::string rec = dir + "/rec.log";
  CanSinkOptions o{*cfg, {{"", "sim:alloc?dir=" + dir}}, rec};
  o.record_max_bytes = 64u << 20;
  auto sink = make_can_sink(std::move(o));
  ASSERT_TRUE(sink) << sink.message();
  CanSink& s = **sink;
  ASSERT_TRUE(s.open().is_ok());

  std::vector<float> pos(kJoints, 0.f), vel(kJoints, 0.f);
  auto frames = [&](int count, int phase) {
    for (int i = 0; i < count; ++i) {
      for (int j = 0; j < kJoints; ++j)
        pos[static_cast<std::size_t>(j)] =
            0.5f * std::sin(0.1f * static_cast<float>(i + phase + j));
      pos[3] = i % 17 == 0 ? NAN : pos[3];   // the damping fallback
      pos[4] = i % 19 == 0 ? 1e6f : pos[4];  // a saturated target
      OutputFrame f;
      f.t_mono_ns = i;
      f.robot_joint_names = names;
      f.robot_position = pos;
      f.robot_velocity = vel;
      if (i % 50 == 49) f.flags |= kFlagEstop;  // damping frames for every motor
      EXPECT_NE(s.send(f), SendResult::kError);
      s.poll();
      // The daemon sends at 50-200 Hz; this loop is much faster, so let the writer catch up
      // before the ring (4096 frames) fills.
      if (i % 100 == 99) {
        EXPECT_TRUE(s.sync_record());
      }
    }
  };
  frames(200, 0);  // warm-up: the joint map, the log's stdio buffer
  ASSERT_TRUE(s.sync_record());
  long n = 0;
  {
    AllocationCounter c;
    frames(500, 3);
    EXPECT_TRUE(s.sync_record());  // the writer's work is counted too
    n = c.stop();
  }
  EXPECT_EQ(n, 0) << "allocations in 500 CanSink::send()/poll() with recording on";
  ASSERT_TRUE(s.sync_record());
  EXPECT_EQ(s.record_detail(), "ok");
  EXPECT_GT(s.nonfinite_targets(), 0u);
  s.close();
  auto log = read_candump_file(rec);
  ASSERT_TRUE(log) << log.message();
  EXPECT_GE(log->size(), 700u * kJoints) << "every sent frame was recorded";
  std::filesystem::remove_all(dir);
}
