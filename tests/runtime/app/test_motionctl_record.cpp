// motionctl record: which frames a recording keeps, and what the files hold.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "runtime/app/motionctl/record.hpp"
#include "runtime/core/npy.hpp"

namespace anim::motionctl {
namespace {

mpk::DecodedFrame frame(int64_t index, float x = 0.f) {
  mpk::DecodedFrame f;
  f.index = index;
  f.segment_id = 1;
  f.text = "walk";
  f.joints = {x, 0.f, 0.f, x, 1.f, 0.f};  // two joints
  return f;
}

std::string temp_base(const char* name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(MotionctlRecorder, KeepsOrderedAndSlightlyReorderedFrames) {
  Recorder r;
  EXPECT_EQ(r.add(frame(100)), Arrival::kKept);
  EXPECT_EQ(r.add(frame(102)), Arrival::kKept);
  EXPECT_EQ(r.add(frame(101)), Arrival::kKept);                      // reordered, not a restart
  EXPECT_EQ(r.add(frame(100 + 2 + kMaxFilledGap)), Arrival::kKept);  // largest fillable gap
  EXPECT_EQ(r.size(), 4u);
}

TEST(MotionctlRecorder, StopsAtARestart) {
  Recorder r;
  ASSERT_EQ(r.add(frame(5000)), Arrival::kKept);
  EXPECT_EQ(r.add(frame(0)), Arrival::kRestarted);
  EXPECT_EQ(r.size(), 1u);
}

TEST(MotionctlRecorder, StopsAtAForwardJumpInsteadOfFillingIt) {
  Recorder r;
  ASSERT_EQ(r.add(frame(10)), Arrival::kKept);
  EXPECT_EQ(r.add(frame(10 + 1 + kMaxFilledGap)), Arrival::kJumped);
  EXPECT_EQ(r.add(frame(1'000'000'000'000)), Arrival::kJumped);
  EXPECT_EQ(r.size(), 1u);
}

TEST(MotionctlRecorder, ExtremeIndicesDoNotOverflow) {
  Recorder r;
  ASSERT_EQ(r.add(frame(std::numeric_limits<int64_t>::min() + 1)), Arrival::kKept);
  EXPECT_EQ(r.add(frame(std::numeric_limits<int64_t>::max())), Arrival::kJumped);
  Recorder q;
  ASSERT_EQ(q.add(frame(std::numeric_limits<int64_t>::max())), Arrival::kKept);
  EXPECT_EQ(q.add(frame(std::numeric_limits<int64_t>::min())), Arrival::kRestarted);
}

TEST(MotionctlWriteRecording, FillsDroppedFramesAndListsThem) {
  Recording rec;
  rec.frames = {frame(7, 0.f), frame(10, 3.f), frame(11, 4.f)};
  const std::string base = temp_base("anim_record_fill");
  ASSERT_TRUE(write_recording(base + ".npy", rec, "test").is_ok());
  auto a = npy::read(base + ".npy");
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->shape, (std::vector<int64_t>{5, 2, 3}));
  const auto v = a->to_float();
  for (int row = 0; row < 5; ++row) EXPECT_FLOAT_EQ(v[static_cast<size_t>(row) * 6], row);
  const std::string json = slurp(base + ".json");
  EXPECT_NE(json.find("\"filled_frames\": [1, 2]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"first_stream_frame\": 7"), std::string::npos) << json;
}

TEST(MotionctlWriteRecording, LeavesOutFramesBeyondAnUnfillableGap) {
  // A caller that bypasses Recorder must not make write_recording allocate the gap.
  Recording rec;
  rec.frames = {frame(0, 0.f), frame(1, 1.f), frame(1'000'000'000'000, 9.f)};
  const std::string base = temp_base("anim_record_gap");
  ASSERT_TRUE(write_recording(base, rec, "test").is_ok());
  auto a = npy::read(base + ".npy");
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 2, 3}));
}

// The sidecar is small and stays in the stream buffer until close; /dev/full fails every write.
TEST(MotionctlWriteRecording, AFullDiskIsAnError) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string base = temp_base("anim_record_full");
  std::filesystem::remove(base + ".json");
  std::filesystem::create_symlink("/dev/full", base + ".json");
  Recording rec;
  rec.frames = {frame(0), frame(1)};
  const Status st = write_recording(base, rec, "test");
  std::filesystem::remove(base + ".json");
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find(".json"), std::string::npos) << st.message();
}

// Rows are counted from the first index, not by stepping the index: at INT64_MAX, i + 1 overflows
// (the loop never ended).
TEST(MotionctlWriteRecording, AnIndexAtTheInt64LimitIsWritten) {
  Recording rec;
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  rec.frames = {frame(kMax - 2, 0.f), frame(kMax, 2.f)};
  const std::string base = temp_base("anim_record_max");
  ASSERT_TRUE(write_recording(base, rec, "test").is_ok());
  auto a = npy::read(base + ".npy");
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_EQ(a->shape, (std::vector<int64_t>{3, 2, 3}));
  EXPECT_FLOAT_EQ(a->to_float()[6], 1.f);  // the filled middle row
}

TEST(MotionctlWriteRecording, RefusesAnEmptyRecording) {
  EXPECT_FALSE(write_recording(temp_base("anim_record_empty"), Recording{}, "test").is_ok());
}

}  // namespace
}  // namespace anim::motionctl
