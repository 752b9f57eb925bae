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
