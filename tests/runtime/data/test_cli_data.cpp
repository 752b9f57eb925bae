// The fixed CLI spellings: `motion bvh joints`, `motion features recover`, `--help` everywhere.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "../../runtime/skeleton/bvh_test_data.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace {

int run(const std::string& args) {
  const std::string cmd = std::string(MOTION_CLI) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string tmp(const std::string& name) {
  return ::testing::TempDir() + "/cli_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace

TEST(CliData, HelpAtEveryLevel) {
  for (const char* a :
       {"--help", "bvh --help", "bvh joints --help", "features --help", "features recover --help",
        "dataset --help", "dataset build --help", "dataset info --help", "features to-bvh --help",
        "features encode --help"}) {
    EXPECT_EQ(run(a), 0) << a;
  }
}

TEST(CliData, BvhJointsWritesWorldPositions) {
  const std::string in = tmp("tiny.bvh"), out = tmp("tiny.npy");
  std::ofstream(in) << anim::test::kTinyBvh;
  ASSERT_EQ(run("bvh joints " + in + " " + out), 0);
  auto a = anim::npy::read(out);
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(a->shape, (std::vector<int64_t>{3, 4, 3}));
  const auto p = a->to_float();
  EXPECT_NEAR(p[2 * 3 + 0], 1.05, 1e-6);  // frame 0, Arm x (see test_fk.cpp)
  ASSERT_EQ(run("bvh joints " + in + " " + out + " --scale 1"), 0);
  auto b = anim::npy::read(out);
  ASSERT_TRUE(b.ok());
  EXPECT_NEAR(b->to_float()[2 * 3 + 0], 105.0, 1e-4);
  EXPECT_EQ(run("bvh joints /nonexistent.bvh " + out), 1);
  std::ofstream(in) << "HIERARCHY\nROOT x\n";
  EXPECT_EQ(run("bvh joints " + in + " " + out), 1);
}

TEST(CliData, FeaturesRecoverHumanML3D) {
  const std::string dir = std::string(ANIM_SHARED_DIR) + "/data/humanml3d-sample/";
  const std::string out = tmp("rec.npy");
  ASSERT_EQ(run("features recover --layout humanml3d " + dir + "new_joint_vecs_012314.npy " + out),
            0);
  auto got = anim::npy::read(out), want = anim::npy::read(dir + "new_joints_012314.npy");
  ASSERT_TRUE(got.ok() && want.ok());
  ASSERT_EQ(got->shape, want->shape);
  const auto g = got->to_float(), w = want->to_float();
  double err = 0;
  for (size_t i = 0; i < g.size(); ++i) err = std::max(err, double(std::abs(g[i] - w[i])));
  EXPECT_LT(err, 1e-5);
  // Wrong width for the layout -> error, not a crash.
  EXPECT_EQ(run("features recover --layout bandai " + dir + "new_joint_vecs_012314.npy " + out), 1);
  EXPECT_NE(run("features recover --layout nope " + dir + "new_joint_vecs_012314.npy " + out), 0);
}
