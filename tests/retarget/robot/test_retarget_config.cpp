// Mapping-config parsing: the shipped configs load and bind; typos and bad values are errors
// naming the file, line and key.
#include <gtest/gtest.h>

#include "retarget/robot/retarget_config.hpp"
#include "retarget/robot/retargeter.hpp"

namespace anim::retarget {
namespace {

const std::string kCfg = std::string(ANIM_SOURCE_DIR) + "/config/robots/";

const std::string kMinimal = R"(
[robot]
urdf = "x.urdf"
[human]
root = "Hips"
[scale]
value = 0.8
[[task]]
link = "pelvis"
human = "Hips"
)";

TEST(RetargetConfig, ShippedConfigsLoad) {
  for (const char* f : {"g1.toml", "h1.toml", "default_humanoid.toml"}) {
    auto c = load_retarget_config(kCfg + f);
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_FALSE(c->tasks.empty());
    EXPECT_EQ(c->human_root, "Hips");
  }
  auto g1 = load_retarget_config(kCfg + "g1.toml");
  EXPECT_EQ(g1->urdf_path, std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/g1_29dof.urdf");
}

TEST(RetargetConfig, MinimalParses) {
  auto c = parse_retarget_config(kMinimal, "/cfg/min.toml");
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->urdf_path, "/cfg/x.urdf");  // relative to the config's folder
  EXPECT_DOUBLE_EQ(c->scale, 0.8);
  ASSERT_EQ(c->tasks.size(), 1u);
  EXPECT_DOUBLE_EQ(c->tasks[0].position_weight, 1.0);
}

void expect_error(const std::string& text, const std::string& fragment) {
  auto c = parse_retarget_config(text, "bad.toml");
  ASSERT_FALSE(c.ok()) << "accepted: " << text;
  EXPECT_NE(c.message().find(fragment), std::string::npos) << c.message();
  EXPECT_NE(c.message().find("bad.toml"), std::string::npos) << c.message();
}

TEST(RetargetConfig, ErrorsNameFileLineAndKey) {
  expect_error("[robot\nurdf = 1", "bad.toml:1");
  expect_error(kMinimal + "position_wieght = 2\n", "position_wieght");
  expect_error(kMinimal + "position_weight = \"heavy\"\n", "expected a number");
  expect_error(kMinimal + "position_weight = -1\n", ">= 0");
  expect_error(kMinimal + "orientation_weight = 1\n", "needs [task.orientation]");
  expect_error(kMinimal + "position_offset = [1, 2]\n", "array of 3");
  expect_error(kMinimal + "anchor_link = \"x\"\n", "anchor_human");
  expect_error(kMinimal + "[task.orientation]\nx = [\"A\", \"B\"]\n", "exactly two");
  expect_error(kMinimal + "[task.orientation]\nx = [\"A\", \"B\"]\nz = \"up\"\nprimary = \"y\"\n",
               "primary");
  expect_error(
      "[robot]\nurdf = \"x\"\n[human]\nroot = \"Hips\"\n[[task]]\nlink=\"a\"\nhuman=\"b\"\n",
      "[scale]");
  expect_error("[human]\nroot = \"Hips\"\n", "[robot]");
  expect_error(kMinimal + "[solver]\niterations = 0\n", "solver.iterations");
}

TEST(RetargetConfig, BindingErrorsNameTheTask) {
  auto c = load_retarget_config(kCfg + "g1.toml");
  ASSERT_TRUE(c.ok());
  auto m = RobotModel::load_urdf_file(c->urdf_path);
  ASSERT_TRUE(m.ok());
  // An input skeleton without the joints the config maps.
  auto r = Retargeter::create(*m, *c, {"Hips", "Spine"});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("g1.toml"), std::string::npos) << r.message();
  auto bad = *c;
  bad.tasks[0].link = "no_such_link";
  auto r2 = Retargeter::create(*m, bad, {"Hips"});
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.message().find("no_such_link"), std::string::npos) << r2.message();
}

}  // namespace
}  // namespace anim::retarget
