// The viewer's robot channels: the FrameTransforms composed from the root down give the URDF
// model's forward kinematics of the sample's joints (placed at the robot_world offset), the
// scene update has a sphere per link and a segment per parent link, and a sample without robot
// values (or with another joint count) is not drawn.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "retarget/robot/robot_model.hpp"
#include "transports/foxglove/robot_frames.hpp"
#include "transports/foxglove/viewer.hpp"

namespace fx = anim::foxglove;
using json = nlohmann::json;

namespace {

const std::string kUrdf = std::string(ANIM_SOURCE_DIR) + "/config/robots/default_humanoid.urdf";

anim::retarget::RobotModel load() {
  auto m = anim::retarget::RobotModel::load_urdf_file(kUrdf);
  EXPECT_TRUE(m) << m.message();
  return std::move(*m);
}

fx::PoseSample sample(const anim::retarget::RobotModel& m, uint32_t seed) {
  fx::PoseSample s;
  s.seq = 42;
  s.t_wall_ns = 1700000000123456789LL;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  s.robot_dof = static_cast<uint16_t>(m.dof());
  for (int j = 0; j < m.dof(); ++j) s.robot_q[static_cast<size_t>(j)] = u(rng);
  s.robot_root_pos = {0.3f, -0.2f, 0.75f};
  Eigen::Quaternionf q =
      Eigen::Quaternionf(Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()));
  s.robot_root_quat = {q.x(), q.y(), q.z(), q.w()};
  return s;
}

Eigen::Isometry3d pose_of(const json& t) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  const auto& r = t["rotation"];
  p.linear() = Eigen::Quaterniond(r["w"], r["x"], r["y"], r["z"]).toRotationMatrix();
  const auto& v = t["translation"];
  p.translation() = Eigen::Vector3d(v["x"], v["y"], v["z"]);
  return p;
}

}  // namespace

TEST(RobotFrames, TransformsComposeToTheModelsForwardKinematics) {
  const auto model = load();
  auto rf = fx::RobotFrames::create(model);
  ASSERT_TRUE(rf) << rf.message();
  const fx::PoseSample s = sample(model, 7);
  ASSERT_TRUE(rf->update(s));

  // Independent FK from the model with the same float inputs.
  Eigen::VectorXd q(model.dof());
  for (int j = 0; j < model.dof(); ++j) q[j] = s.robot_q[static_cast<size_t>(j)];
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() = Eigen::Vector3d(0.3f, -0.2f, 0.75f);
  base.linear() = Eigen::Quaterniond(s.robot_root_quat[3], s.robot_root_quat[0],
                                     s.robot_root_quat[1], s.robot_root_quat[2])
                      .normalized()
                      .toRotationMatrix();
  std::vector<Eigen::Isometry3d> fk;
  model.forward_kinematics(base, q, fk);

  const json j = json::parse(rf->transforms_json(s));
  const auto& tfs = j["transforms"];
  ASSERT_EQ(tfs.size(), model.links().size() + 1);
  EXPECT_EQ(tfs[0]["parent_frame_id"], "motion");
  EXPECT_EQ(tfs[0]["child_frame_id"], "robot_world");
  std::map<std::string, Eigen::Isometry3d> world{{"motion", Eigen::Isometry3d::Identity()}};
  for (const auto& t : tfs) {
    EXPECT_EQ(t["timestamp"]["sec"], 1700000000);
    EXPECT_EQ(t["timestamp"]["nsec"], 123456789);
    const std::string parent = t["parent_frame_id"];
    ASSERT_TRUE(world.count(parent)) << "parent " << parent << " before its child";
    world[t["child_frame_id"]] = world[parent] * pose_of(t);
  }
  const Eigen::Vector3d off(fx::kRobotWorldOffset[0], fx::kRobotWorldOffset[1],
                            fx::kRobotWorldOffset[2]);
  for (size_t i = 0; i < model.links().size(); ++i) {
    const auto& name = model.links()[i].name;
    ASSERT_TRUE(world.count(name)) << name;
    EXPECT_LT((world[name].translation() - (fk[i].translation() + off)).norm(), 1e-9) << name;
    EXPECT_LT((world[name].linear() - fk[i].linear()).norm(), 1e-9) << name;
  }
  // The base's transform is the sample's root pose itself.
  EXPECT_EQ(tfs[1]["parent_frame_id"], "robot_world");
  EXPECT_EQ(tfs[1]["child_frame_id"], model.links()[0].name);
  EXPECT_NEAR(tfs[1]["translation"]["z"].get<double>(), 0.75f, 1e-12);

  const json sc = json::parse(rf->scene_json(s));
  const auto& e = sc["entities"][0];
  EXPECT_EQ(e["id"], "robot");
  EXPECT_EQ(e["frame_id"], "robot_world");
  ASSERT_EQ(e["spheres"].size(), model.links().size());
  EXPECT_EQ(e["lines"][0]["points"].size(), 2 * (model.links().size() - 1));
  const auto& p5 = e["spheres"][5]["pose"]["position"];
  EXPECT_NEAR(p5["x"].get<double>(), fk[5].translation().x(), 1e-12);
  EXPECT_EQ(e["metadata"][0]["value"], "42");
}

TEST(RobotFrames, SamplesWithoutTheRobotsJointsAreNotDrawn) {
  const auto model = load();
  auto rf = fx::RobotFrames::create(model);
  ASSERT_TRUE(rf);
  fx::PoseSample s = sample(model, 1);
  s.robot_dof = 0;
  EXPECT_FALSE(rf->update(s));
  s.robot_dof = static_cast<uint16_t>(model.dof() - 1);
  EXPECT_FALSE(rf->update(s));
  s = sample(model, 1);
  s.robot_root_quat = {0, 0, 0, 0};
  EXPECT_FALSE(rf->update(s));
}

TEST(RobotFrames, RobotChannelsOnlyWithARobot) {
  auto topics = [](bool robot) {
    std::vector<std::string> t;
    for (const auto& c : fx::Viewer::channels(robot)) t.push_back(c.topic);
    return t;
  };
  const auto without = topics(false), with = topics(true);
  EXPECT_EQ(std::count(without.begin(), without.end(), "/motion/robot/transforms"), 0);
  EXPECT_EQ(std::count(without.begin(), without.end(), "/motion/robot/scene"), 0);
  EXPECT_EQ(std::count(with.begin(), with.end(), "/motion/robot/transforms"), 1);
  EXPECT_EQ(std::count(with.begin(), with.end(), "/motion/robot/scene"), 1);
  for (const auto& c : fx::Viewer::channels(true))
    if (c.topic == "/motion/robot/transforms") {
      EXPECT_EQ(c.schema_name, "foxglove.FrameTransforms");
      EXPECT_EQ(json::parse(c.schema)["properties"]["transforms"]["type"], "array");
    }
}
