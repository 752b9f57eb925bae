// BVH parser: accepted variants and malformed inputs (errors with file and line, no crash/hang).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "bvh_test_data.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace sk = anim::skeleton;

namespace {

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << "test setup: '" << from << "' not found";
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

// Expects a parse error mentioning "bad.bvh:<line>:" and `fragment`.
void expect_error(const std::string& text, int line, const std::string& fragment) {
  auto r = sk::parse_bvh(text, "bad.bvh", 0.01);
  ASSERT_FALSE(r.ok()) << "accepted malformed input";
  EXPECT_EQ(r.status().code(), anim::Errc::kParseError);
  const std::string prefix = "bad.bvh:" + std::to_string(line) + ":";
  EXPECT_EQ(r.message().rfind(prefix, 0), 0u) << r.message();
  EXPECT_NE(r.message().find(fragment), std::string::npos) << r.message();
}

}  // namespace

TEST(BvhParser, ReadsTinyFile) {
  auto m = sk::parse_bvh(anim::test::kTinyBvh, "tiny.bvh");
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_EQ(m->skeleton.names, (std::vector<std::string>{"Hips", "Chest", "Arm", "Tail"}));
  EXPECT_EQ(m->skeleton.parents, (std::vector<int>{-1, 0, 1, 0}));
  EXPECT_NEAR(m->fps(), 30.0, 1e-3);
  EXPECT_TRUE(m->skeleton.has_end_site[2]);
  EXPECT_NEAR(m->skeleton.end_sites[2].y(), 0.03, 1e-12);
  EXPECT_EQ(m->channels[3].size(), 3u);
  EXPECT_EQ(m->skeleton.index_of("Arm"), 2);
  EXPECT_EQ(m->skeleton.index_of("Nope"), -1);
}

TEST(BvhParser, CrlfTabsAndExtraWhitespaceGiveTheSameMotion) {
  std::string crlf;
  for (char c : std::string(anim::test::kTinyBvh)) {
    if (c == '\n') {
      crlf += " \t\r\n";
    } else if (c == ' ') {
      crlf += " \t ";
    } else {
      crlf += c;
    }
  }
  crlf = "\n\n" + crlf + "\r\n\r\n";
  auto a = sk::parse_bvh(anim::test::kTinyBvh, "a.bvh");
  auto b = sk::parse_bvh(crlf, "b.bvh");
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(b.ok()) << b.message();
  const auto pa = sk::world_positions(*a), pb = sk::world_positions(*b);
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_EQ(pa[i], pb[i]);
}

TEST(BvhParser, AnyRotationOrderAndLeadingPlus) {
  std::string t = replace(anim::test::kTinyBvh, "CHANNELS 3 Zrotation Xrotation Yrotation",
                          "CHANNELS 3 yrotation ZROTATION Xrotation");
  t = replace(t, "100 200 300", "+100 200 3e2");
  auto m = sk::parse_bvh(t, "x.bvh");
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_EQ(m->channels[1][0], sk::Channel::kYrotation);
  EXPECT_NEAR(m->root_translation(0).z(), 3.0, 1e-12);
}

TEST(BvhParser, ZeroFramesIsValid) {
  std::string t(anim::test::kTinyBvh);
  t = t.substr(0, t.find("Frames:")) + "Frames: 0\nFrame Time: 0.01\n";
  auto m = sk::parse_bvh(t, "z.bvh");
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_EQ(m->frames, 0);
  EXPECT_TRUE(sk::world_positions(*m).empty());
}

TEST(BvhParser, EmptyFile) {
  expect_error("", 1, "empty file");
  expect_error("  \r\n\n\t", 3, "empty file");
}

TEST(BvhParser, TruncatedMotionBlock) {
  std::string t(anim::test::kTinyBvh);
  t = t.substr(0, t.rfind("0 -4 2"));
  expect_error(t, 31, "truncated MOTION block: frame 3 of 3 has 12 of 15");
  // Fewer frame lines than announced.
  std::string t2(anim::test::kTinyBvh);
  t2 = t2.substr(0, t2.find("0 0 0 90 90"));
  expect_error(t2, 27, "truncated MOTION");
}

TEST(BvhParser, TruncatedHierarchy) {
  std::string t(anim::test::kTinyBvh);
  t = t.substr(0, t.find("  JOINT Tail"));
  expect_error(t, 20, "end of file inside HIERARCHY");
}

TEST(BvhParser, WrongChannelCounts) {
  expect_error(replace(anim::test::kTinyBvh, "CHANNELS 3 Xrotation Yrotation Zrotation",
                       "CHANNELS 4 Xrotation Yrotation Zrotation"),
               13, "lists only 3");
  expect_error(replace(anim::test::kTinyBvh, "CHANNELS 3 Xrotation Yrotation Zrotation",
                       "CHANNELS 2 Xrotation Yrotation Zrotation"),
               13, "extra names");
  expect_error(replace(anim::test::kTinyBvh, "CHANNELS 3 Xrotation Yrotation Zrotation",
                       "CHANNELS 9 Xrotation Yrotation Zrotation"),
               13, "0..6");
  expect_error(replace(anim::test::kTinyBvh, "CHANNELS 3 Xrotation Yrotation Zrotation",
                       "CHANNELS 3 Xrotation Xrotation Zrotation"),
               13, "duplicate channel");
  expect_error(replace(anim::test::kTinyBvh, "CHANNELS 3 Xrotation Yrotation Zrotation",
                       "CHANNELS 3 Xrotation Wrotation Zrotation"),
               13, "unknown channel");
  // A frame line with one value too few / too many.
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 0 0  0 0 90  0 0 0  1 -4 0",
                       "0 0 0 90 0 0  0 0 90  0 0 0  1 -4"),
               30, "has 14 values, expected 15");
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 0 0  0 0 90  0 0 0  1 -4 0",
                       "0 0 0 90 0 0  0 0 90  0 0 0  1 -4 0 7"),
               30, "more than 15 values");
}

TEST(BvhParser, NonNumbersAndNaN) {
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 90 0", "0 0 0 90 abc 0"), 31,
               "not a finite number: 'abc'");
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 90 0", "0 0 0 90 nan 0"), 31,
               "not a finite number");
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 90 0", "0 0 0 90 inf 0"), 31,
               "not a finite number");
  expect_error(replace(anim::test::kTinyBvh, "0 0 0 90 90 0", "0 0 0 90 1e999 0"), 31,
               "not a finite number");
  expect_error(replace(anim::test::kTinyBvh, "OFFSET 5 0 0", "OFFSET 5 x 0"), 12,
               "OFFSET needs 3 finite numbers");
  expect_error(replace(anim::test::kTinyBvh, "OFFSET 5 0 0", "OFFSET 5 0"), 12, "OFFSET needs 3");
  expect_error(replace(anim::test::kTinyBvh, "Frame Time: 0.0333333", "Frame Time: -1"), 28,
               "Frame Time");
  expect_error(replace(anim::test::kTinyBvh, "Frames: 3", "Frames: 2.5"), 27, "Frames:");
  // The message names the rejected value, not the word after it.
  expect_error(replace(anim::test::kTinyBvh, "Frame Time: 0.0333333", "Frame Time: 0"), 28,
               "Frame Time: must be in (0, 3600] seconds, found 0");
}

TEST(BvhParser, ExportKeepsAnyValidFrameTime) {
  // Found by fuzz_bvh: a tiny frame time was written as "0" and the export no longer read.
  for (const double dt : {3.33333e-14, 1.0 / 30.0, 1.0 / 120.0, 3600.0}) {
    auto m = sk::parse_bvh(anim::test::kTinyBvh, "tiny.bvh", 0.01);
    ASSERT_TRUE(m.ok()) << m.message();
    m->frame_time = dt;
    auto again = sk::parse_bvh(sk::format_bvh(*m), "export.bvh", 0.01);
    ASSERT_TRUE(again.ok()) << again.message();
    EXPECT_EQ(again->frame_time, dt);
  }
}

TEST(BvhParser, AbsurdFrameCountsAreRejectedWithoutAllocating) {
  expect_error(replace(anim::test::kTinyBvh, "Frames: 3", "Frames: 99999999999999"), 27,
               "exceeds the limit");
  expect_error(replace(anim::test::kTinyBvh, "Frames: 3", "Frames: 9000000"), 27, "cannot fit");
}

TEST(BvhParser, ChannelLessJointsCannotRequestUnboundedPoses) {
  // No channels means no bytes per frame, so only the pose cap stops this 10 kB file from
  // asking for 255 x 9e6 poses (about 130 GB).
  std::string t = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  for (int i = 0; i < 254; ++i) {
    t += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 0 1\nCHANNELS 0\n}\n";
  }
  t += "}\nMOTION\nFrames: 9000000\nFrame Time: 0.1\n";
  expect_error(t, 1278, "9000000 x 255 joints exceeds the limit of 20000000 stored poses");
  // Within the cap the same skeleton parses: channel-less frames are valid, just static.
  anim::skeleton::BvhReadOptions opt;
  opt.max_poses = 255 * 10;
  auto m = anim::skeleton::parse_bvh(replace(t, "Frames: 9000000", "Frames: 10"), "t.bvh", opt);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->frames, 10);
  EXPECT_FALSE(
      anim::skeleton::parse_bvh(replace(t, "Frames: 9000000", "Frames: 11"), "t.bvh", opt).ok());
}

TEST(BvhParser, FileEndingInsideAFrameLine) {
  // Enough bytes for the size check (trailing blanks), but the last frame stops after 5 values.
  std::string t =
      replace(anim::test::kTinyBvh, "Frames: 3", "Frames: 4") + "1 2 3 4 5" + std::string(200, ' ');
  expect_error(t, 32, "truncated MOTION block: frame 4 of 4 has 5 of 15 values");
  expect_error(replace(anim::test::kTinyBvh, "Frames: 3", "Frames: 1e300"), 27, "limit");
}

TEST(BvhParser, StructuralErrors) {
  expect_error("HIERARCHY\nJOINT A\n{\n", 2, "JOINT outside ROOT");
  expect_error("MOTION\n", 1, "expected 'HIERARCHY'");
  expect_error(replace(anim::test::kTinyBvh, "JOINT Tail", "JOINT Chest"), 20,
               "duplicate joint name");
  expect_error(replace(anim::test::kTinyBvh, "MOTION", "}\nMOTION"), 26, "expected MOTION");
  expect_error(replace(anim::test::kTinyBvh, "MOTION", "ROOT Other\n{\n}\nMOTION"), 26,
               "more than one ROOT");
  expect_error(std::string(anim::test::kTinyBvh) + "1 2 3\n", 32, "unexpected data after");
}

TEST(BvhParser, BinaryGarbageNeverCrashes) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 200; ++trial) {
    std::string g(static_cast<size_t>(rng() % 2000), '\0');
    for (char& c : g) c = static_cast<char>(rng() & 0xff);
    if (trial % 2 == 0) g = "HIERARCHY\nROOT " + g;  // garbage after a valid start
    auto r = sk::parse_bvh(g, "garbage.bvh");
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.message().rfind("garbage.bvh:", 0), 0u) << r.message();
  }
  auto nul = sk::parse_bvh(std::string("HIERARCHY\n\0\0\x01", 13), "nul.bvh");
  ASSERT_FALSE(nul.ok());
  EXPECT_NE(nul.message().find("nul.bvh:2: NUL byte"), std::string::npos) << nul.message();
}

TEST(BvhParser, EveryPrefixIsHandled) {
  // Cutting the file anywhere must give an error (or, at the very end, the motion) — never a crash.
  const std::string full(anim::test::kTinyBvh);
  int ok = 0;
  for (size_t n = 0; n < full.size(); ++n) {
    auto r = sk::parse_bvh(full.substr(0, n), "cut.bvh");
    if (r.ok()) {
      ++ok;
    } else {
      EXPECT_EQ(r.message().rfind("cut.bvh:", 0), 0u) << r.message();
    }
  }
  // Only cuts inside the trailing "0 -4 2\n" whitespace/last digit region can still parse.
  EXPECT_LE(ok, 2);
}

TEST(BvhParser, MissingFileIsNotFound) {
  auto r = sk::read_bvh("/nonexistent/dir/x.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), anim::Errc::kNotFound);
  EXPECT_NE(r.message().find("/nonexistent/dir/x.bvh"), std::string::npos);
}

TEST(BvhParser, DeepNestingIsBounded) {
  std::string t = "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  for (int i = 0; i < 5000; ++i)
    t += "JOINT J" + std::to_string(i) + "\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
  auto r = sk::parse_bvh(t, "deep.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("more than 4096 joints"), std::string::npos) << r.message();
}
