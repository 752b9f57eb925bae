// `motion safety check|filter` (built as motion_safety_cli from the same sources).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "runtime/core/npy.hpp"

namespace {

struct CliRun {
  int code;
  std::string out;
};

CliRun run(const std::string& args) {
  const std::string cmd = std::string(SAFETY_CLI) + " " + args + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  CliRun r{-1, ""};
  if (!f) return r;
  char buf[4096];
  while (fgets(buf, sizeof buf, f)) r.out += buf;
  const int st = pclose(f);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

const std::string kUrdf = std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/g1_29dof.urdf";
const std::string kConfig = std::string(ANIM_SOURCE_DIR) + "/config/safety/default.toml";

TEST(SafetyCli, CheckPrintsTheResolvedLimits) {
  if (!std::filesystem::exists(kUrdf)) GTEST_SKIP();
  const CliRun r = run("safety check " + kConfig + " --urdf " + kUrdf);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("left_knee_joint"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("29 joints OK"), std::string::npos) << r.out;
}

TEST(SafetyCli, CheckFailsWithKeyAndLine) {
  const auto dir = std::filesystem::temp_directory_path() / "anim_safety_cli";
  std::filesystem::create_directories(dir);
  const auto bad = (dir / "bad.toml").string();
  std::ofstream(bad) << "[safety]\nrate_hz = 50\nwatchdog_timout_s = 0.1\n";
  const CliRun r = run("safety check " + bad);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("motion safety check: " + bad + ":3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("watchdog_timout_s"), std::string::npos) << r.out;
}

TEST(SafetyCli, FilterLimitsATrajectory) {
  if (!std::filesystem::exists(kUrdf)) GTEST_SKIP();
  const auto dir = std::filesystem::temp_directory_path() / "anim_safety_cli";
  std::filesystem::create_directories(dir);
  const std::string in = (dir / "in.npy").string(), out = (dir / "out.npy").string();
  std::vector<float> x(100 * 29, 0.0f);
  for (int t = 50; t < 100; ++t) x[t * 29 + 3] = 1.0f;  // left_knee_joint steps by 1 rad
  ASSERT_TRUE(anim::npy::write(in, {100, 29}, x).is_ok());
  const CliRun r =
      run("safety filter " + in + " " + out + " --config " + kConfig + " --urdf " + kUrdf);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("frames 100"), std::string::npos) << r.out;
  auto y = anim::npy::read(out);
  ASSERT_TRUE(y.ok()) << y.message();
  const auto v = y->to_float();
  ASSERT_EQ(v.size(), x.size());
  EXPECT_LT(v[51 * 29 + 3], 0.1f);  // could not jump
  EXPECT_NEAR(v[99 * 29 + 3], 1.0f, 1e-4f);
  const CliRun bad = run("safety filter " + in + " " + out + " --config " + kConfig);
  EXPECT_EQ(bad.code, 1) << bad.out;  // no URDF and no joint_order in the config
}

}  // namespace
