#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "transports/can/candump.hpp"

using namespace anim::transports::can;

TEST(Candump, FormatsLikeCandump) {
  CanFrame f = CanFrame::standard(
      0x44B, std::array<std::uint8_t, 8>{0x2F, 0x7E, 0x4A, 0x8F, 0x5C, 0xE7, 0x6A, 0x31});
  EXPECT_EQ(format_candump_line(1436509052249713000LL, "vcan0", f),
            "(1436509052.249713) vcan0 44B#2F7E4A8F5CE76A31\n");
  CanFrame e;
  e.id = 0x1ABCDEF | kEffFlag;
  e.len = 2;
  e.data[0] = 0x01;
  e.data[1] = 0xA0;
  EXPECT_EQ(format_frame(e), "01ABCDEF#01A0");
  CanFrame r;
  r.id = 0x123 | kRtrFlag;
  EXPECT_EQ(format_frame(r), "123#R");
  CanFrame fd;
  fd.id = 0x7FF;
  fd.fd = true;
  fd.fd_flags = kFdBrs;
  fd.len = 12;
  for (int i = 0; i < 12; ++i) fd.data[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(format_frame(fd), "7FF##1000102030405060708090A0B");
  CanFrame err;
  err.id = kErrFlag | 0x40;
  err.len = 8;
  EXPECT_EQ(format_frame(err), "20000040#0000000000000000");
  CanFrame empty;
  empty.id = 0x001;
  EXPECT_EQ(format_frame(empty), "001#");
}

TEST(Candump, ParsesEveryVariantAndRoundTrips) {
  const char* lines[] = {
      "(1436509052.249713) vcan0 44B#2F7E4A8F5CE76A31",
      "(0000000001.000001) can0 01ABCDEF#01A0",
      "(1.5) can1 123#R",
      "(2.000000) can0 7FF##1000102030405060708090A0B",
      "(3.000000) can0 20000040#0000000000000000",
      "(4.000000) can0 001#",
      "(5.000000) can0 001#11.22.33 R",  // dots and candump -x direction field
  };
  for (const char* l : lines) {
    auto e = parse_candump_line(l);
    ASSERT_TRUE(e) << l << ": " << e.message();
    if (std::string(l).find('.') != std::string::npos &&
        std::string(l).find("11.22") != std::string::npos) {
      EXPECT_EQ(e->frame.len, 3);
      EXPECT_EQ(e->frame.data[2], 0x33);
      continue;
    }
    // Canonical lines print back identically (timestamp normalised to 6 digits).
    const std::string again = format_frame(e->frame);
    EXPECT_NE(std::string(l).find(again), std::string::npos) << l << " -> " << again;
  }
  auto a = parse_candump_line("(1436509052.249713) vcan0 44B#2F7E4A8F5CE76A31");
  EXPECT_EQ(a->t_ns, 1436509052249713000LL);
  EXPECT_EQ(a->iface, "vcan0");
  auto ns = parse_candump_line("(1.000000001) vcan0 001#");  // candump -N
  EXPECT_EQ(ns->t_ns, 1000000001LL);
  auto rtr = parse_candump_line("(1.5) can1 123#R");
  EXPECT_TRUE(rtr->frame.rtr());
  // The requested length of a remote frame survives writing back (found by fuzz_candump).
  auto rtr8 = parse_candump_line("(1.5) can1 7FF#R8");
  ASSERT_TRUE(rtr8);
  EXPECT_EQ(rtr8->frame.len, 8);
  EXPECT_EQ(format_frame(rtr8->frame), "7FF#R8");
  auto err = parse_candump_line("(3.0) can0 20000040#0000000000000000");
  EXPECT_TRUE(err->frame.error());
  auto fd = parse_candump_line("(2.0) can0 7FF##1000102030405060708090A0B");
  EXPECT_TRUE(fd->frame.fd);
  EXPECT_EQ(fd->frame.fd_flags, kFdBrs);
  EXPECT_EQ(fd->frame.len, 12);
  // candump on Linux 6.x prints the FDF bit too: "##5" is BRS.
  auto fdf = parse_candump_line("(2.0) vcan0 042##50708");
  ASSERT_TRUE(fdf) << fdf.message();
  EXPECT_EQ(fdf->frame.fd_flags, kFdBrs);
  EXPECT_EQ(fdf->frame.len, 2);
}

TEST(Candump, RejectsBadLinesWithReasons) {
  EXPECT_EQ(parse_candump_line("# comment").status().code(), anim::Errc::kNotFound);
  EXPECT_EQ(parse_candump_line("").status().code(), anim::Errc::kNotFound);
  for (const char* bad :
       {"(1.0) can0 12#00", "(1.0) can0 800#00", "(1.0) can0 123#0",
        "(1.0) can0 123#001122334455667788", "(1.0) can0 123##1001122334455667788",
        "(x.0) can0 123#00", "(1.0 can0 123#00", "(1.0) can0", "(1.0) can0 123#00 X",
        "(1.0) can0 123#ZZ"}) {
    auto e = parse_candump_line(bad);
    EXPECT_FALSE(e) << bad;
    EXPECT_EQ(e.status().code(), anim::Errc::kParseError) << bad;
  }
  // A NUL in the interface name could not be written back (found by fuzz_candump).
  const std::string nul("(1.0) ca\0n0 123#00", 18);
  EXPECT_EQ(parse_candump_line(nul).status().code(), anim::Errc::kParseError);
}

// A full disk must not pass for a quiet bus: the writer reports the first failed write or
// flush, and close() says how many lines were lost.
TEST(Candump, WriterReportsAFullDisk) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  CandumpWriter w;
  ASSERT_TRUE(w.open("/dev/full"));
  const CanFrame f = CanFrame::standard(1, std::array<std::uint8_t, 1>{0x11});
  bool all_ok = true;
  for (int i = 0; i < 1000; ++i)
    all_ok = w.write(1'700'000'000'000'000'000LL + i, "can0", f) && all_ok;
  all_ok = w.flush() && all_ok;
  EXPECT_FALSE(all_ok);
  EXPECT_TRUE(w.failed());
  auto st = w.close();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("No space left"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("lost"), std::string::npos) << st.message();
}

// The daemon's CAN sink appends: a restart after a crash keeps the crashed run's log.
TEST(Candump, AppendKeepsTheEarlierLog) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("anim_candump_append_" + std::to_string(::getpid()) + ".log");
  const CanFrame f = CanFrame::standard(7, std::array<std::uint8_t, 1>{0x22});
  for (int run = 0; run < 2; ++run) {
    CandumpWriter w;
    ASSERT_TRUE(w.open(path.string(), /*append=*/true));
    ASSERT_TRUE(w.write(1'700'000'000'000'000'000LL + run, "robot", f));
    ASSERT_TRUE(w.close());
  }
  auto r = read_candump_file(path.string());
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(r->size(), 2u);
  CandumpWriter t;
  ASSERT_TRUE(t.open(path.string()));  // the default (motion can record OUT) truncates
  ASSERT_TRUE(t.close());
  EXPECT_EQ(std::filesystem::file_size(path), 0u);
  std::filesystem::remove(path);
}

TEST(Candump, FileRoundTripAndLineNumbersInErrors) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("anim_candump_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "a.log").string();
  {
    CandumpWriter w;
    ASSERT_TRUE(w.open(path));
    for (int i = 0; i < 100; ++i) {
      CanFrame f =
          CanFrame::standard(static_cast<std::uint32_t>(i + 1),
                             std::array<std::uint8_t, 2>{static_cast<std::uint8_t>(i), 0xAA});
      ASSERT_TRUE(w.write(1'700'000'000'000'000'000LL + i * 1'000'000LL, "robot", f));
    }
    EXPECT_EQ(w.lines(), 100u);
  }
  auto r = read_candump_file(path);
  ASSERT_TRUE(r) << r.message();
  ASSERT_EQ(r->size(), 100u);
  EXPECT_EQ((*r)[42].frame.data[0], 42);
  EXPECT_EQ((*r)[42].t_ns - (*r)[41].t_ns, 1'000'000);
  EXPECT_EQ((*r)[0].iface, "robot");

  const std::string bad = (dir / "bad.log").string();
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("# header\n(1.0) can0 001#00\n(1.1) can0 001#0\n", f);
  std::fclose(f);
  auto e = read_candump_file(bad);
  ASSERT_FALSE(e);
  EXPECT_NE(e.message().find("bad.log:3:"), std::string::npos) << e.message();
  EXPECT_FALSE(read_candump_file((dir / "missing.log").string()));
  std::filesystem::remove_all(dir);
}

namespace {
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const char* tag)
      : path(std::filesystem::temp_directory_path() /
             (std::string("anim_candump_") + tag + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

CanFrame numbered(int i) {
  return CanFrame::standard(1, std::array<std::uint8_t, 2>{static_cast<std::uint8_t>(i >> 8),
                                                           static_cast<std::uint8_t>(i)});
}
int number_of(const LogEntry& e) { return (e.frame.data[0] << 8) | e.frame.data[1]; }
constexpr std::int64_t kT0 = 1'700'000'000'000'000'000LL;
}  // namespace

// The daemon's log grew without bound (~5 GB a day for a G1) and was never reopened, so
// logrotate freed nothing: past the cap the file becomes PATH.prev (replacing the older one).
TEST(Candump, SizeCapRotatesToDotOne) {
  TempDir dir("cap");
  const std::string path = (dir.path / "robot.log").string();
  const std::size_t line = format_candump_line(kT0, "robot", numbered(0)).size();
  const std::uint64_t cap = 5 * line + line / 2;  // room for 5 lines
  CandumpWriter w;
  ASSERT_TRUE(w.open(path, /*append=*/true, cap));
  for (int i = 0; i < 23; ++i) ASSERT_TRUE(w.write(kT0 + i, "robot", numbered(i))) << i;
  EXPECT_EQ(w.rotations(), 4u);  // 23 lines = 4 full files of 5 + 3
  ASSERT_TRUE(w.close());
  EXPECT_LE(std::filesystem::file_size(path), cap);
  EXPECT_LE(std::filesystem::file_size(path + ".prev"), cap);
  EXPECT_FALSE(std::filesystem::exists(path + ".2"));
  auto cur = read_candump_file(path);
  auto old = read_candump_file(path + ".prev");
  ASSERT_TRUE(cur) << cur.message();
  ASSERT_TRUE(old) << old.message();
  // Nothing between the two files is lost: PATH.prev holds 15..19, PATH 20..22.
  ASSERT_EQ(old->size(), 5u);
  ASSERT_EQ(cur->size(), 3u);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(number_of((*old)[static_cast<std::size_t>(k)]), 15 + k);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(number_of((*cur)[static_cast<std::size_t>(k)]), 20 + k);

  // A restart appends to PATH and counts what it already holds toward the cap.
  CandumpWriter again;
  ASSERT_TRUE(again.open(path, /*append=*/true, cap));
  EXPECT_EQ(again.bytes(), 3 * line);
  for (int i = 23; i < 26; ++i) ASSERT_TRUE(again.write(kT0 + i, "robot", numbered(i)));
  EXPECT_EQ(again.rotations(), 1u);
  ASSERT_TRUE(again.close());
  auto rotated = read_candump_file(path + ".prev");
  ASSERT_TRUE(rotated) << rotated.message();
  ASSERT_EQ(rotated->size(), 5u);
  EXPECT_EQ(number_of(rotated->back()), 24);
}

// A rotation that cannot happen must say so and stop the log, not grow it past the cap.
TEST(Candump, AFailedRotationStopsTheLogAndSaysWhy) {
  TempDir dir("rotfail");
  const std::string path = (dir.path / "robot.log").string();
  std::filesystem::create_directories(path + ".prev/keep");  // a directory cannot be replaced
  const std::size_t line = format_candump_line(kT0, "robot", numbered(0)).size();
  CandumpWriter w;
  ASSERT_TRUE(w.open(path, /*append=*/true, 2 * line));
  EXPECT_TRUE(w.write(kT0, "robot", numbered(0)));
  EXPECT_TRUE(w.write(kT0 + 1, "robot", numbered(1)));
  EXPECT_FALSE(w.write(kT0 + 2, "robot", numbered(2)));
  EXPECT_FALSE(w.write(kT0 + 3, "robot", numbered(3)));
  EXPECT_TRUE(w.failed());
  EXPECT_EQ(w.error_op(), CandumpWriter::Op::kRotate);
  EXPECT_EQ(w.lines_lost(), 2u);
  const std::string msg = w.error_message();
  EXPECT_NE(msg.find("cannot rotate to '" + path + ".prev'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2 lost"), std::string::npos) << msg;
  auto st = w.close();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("cannot rotate"), std::string::npos) << st.message();
  EXPECT_EQ(std::filesystem::file_size(path), 2 * line);  // the two lines before the failure
}

// logrotate (without copytruncate) moves the file and signals: reopen() starts a new PATH.
TEST(Candump, ReopenStartsANewFileAfterLogrotateMovedIt) {
  TempDir dir("reopen");
  const std::string path = (dir.path / "robot.log").string();
  CandumpWriter w;
  ASSERT_TRUE(w.open(path, /*append=*/true));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(w.write(kT0 + i, "robot", numbered(i)));
  ASSERT_TRUE(w.flush());
  std::filesystem::rename(path, path + ".moved");
  ASSERT_TRUE(w.reopen());
  for (int i = 3; i < 5; ++i) ASSERT_TRUE(w.write(kT0 + i, "robot", numbered(i)));
  ASSERT_TRUE(w.close());
  auto moved = read_candump_file(path + ".moved");
  auto fresh = read_candump_file(path);
  ASSERT_TRUE(moved) << moved.message();
  ASSERT_TRUE(fresh) << fresh.message();
  EXPECT_EQ(moved->size(), 3u);
  ASSERT_EQ(fresh->size(), 2u);
  EXPECT_EQ(number_of(fresh->front()), 3);
}
