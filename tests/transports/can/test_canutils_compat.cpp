// Debian's can-utils must accept our candump logs: log2asc parses our file and asc2log turns the
// ASC back into a candump log that our reader parses to the same frames and relative timing.
// (canplayer itself needs a real CAN interface, which these machines lack: docs/can.md.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "transports/can/candump.hpp"
#include "transports/can/mit_codec.hpp"

using namespace anim::transports::can;

namespace {
bool have(const char* tool) {
  return std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) == 0;
}
}  // namespace

TEST(CanUtilsCompat, Log2AscAndAsc2LogRoundTrip) {
  if (!have("log2asc") || !have("asc2log")) GTEST_SKIP() << "can-utils not installed";
  const auto dir =
      std::filesystem::temp_directory_path() / ("anim_canutils_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string ours = (dir / "ours.log").string(), asc = (dir / "x.asc").string(),
                    back = (dir / "back.log").string();
  std::vector<CanFrame> frames;
  frames.push_back(encode_command(1, {0.5f, -1.f, 40.f, 1.f, 2.f}, {}).frame);
  frames.push_back(special_frame(2, MitSpecial::kEnter));
  frames.push_back(
      encode_reply(0, MitVariant::kCubeMars, MitReply{1, 0.5f, 0, 0, true, 40, 0, 0}, {}));
  CanFrame ext;
  ext.id = 0x1ABCDEF0 | kEffFlag;
  ext.len = 2;
  ext.data[0] = 1;
  ext.data[1] = 2;
  frames.push_back(ext);
  CanFrame rtr;
  rtr.id = 0x123 | kRtrFlag;
  frames.push_back(rtr);
  CanFrame fd;
  fd.id = 0x7FF;
  fd.fd = true;
  fd.fd_flags = kFdBrs;
  fd.len = 12;
  for (int i = 0; i < 12; ++i) fd.data[i] = static_cast<std::uint8_t>(i * 17);
  frames.push_back(fd);
  CanFrame empty;
  empty.id = 0x001;
  frames.push_back(empty);
  const std::int64_t t0 = 1'700'000'000'000'100'000LL;
  {
    CandumpWriter w;
    ASSERT_TRUE(w.open(ours));
    for (std::size_t i = 0; i < frames.size(); ++i)
      w.write(t0 + static_cast<std::int64_t>(i) * 1'234'000, "robot", frames[i]);
  }
  ASSERT_EQ(std::system(("log2asc -I " + ours + " -O " + asc + " robot 2>/dev/null").c_str()), 0);
  std::ifstream a(asc);
  std::stringstream ss;
  ss << a.rdbuf();
  EXPECT_NE(ss.str().find("d 8 FF FF FF FF FF FF FF FC"), std::string::npos)
      << "ASC lacks our enable frame:\n"
      << ss.str();
  EXPECT_NE(ss.str().find("CANFD"), std::string::npos) << ss.str();
  ASSERT_EQ(std::system(("asc2log -I " + asc + " -O " + back + " 2>/dev/null").c_str()), 0);
  auto r = read_candump_file(back);
  ASSERT_TRUE(r) << r.message();
  ASSERT_EQ(r->size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ((*r)[i].frame, frames[i])
        << i << ": " << format_frame((*r)[i].frame) << " vs " << format_frame(frames[i]);
    if (i > 0) {
      EXPECT_EQ((*r)[i].t_ns - (*r)[i - 1].t_ns, 1234000) << i;
    }
  }
  std::filesystem::remove_all(dir);
}
