// URDF loading (joint order, limits, base detection), our kinematics against orocos-kdl, and
// clear errors on bad URDFs.
#include <gtest/gtest.h>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/jntarray.hpp>
#include <random>

#include "retarget/robot/kdl_tree.hpp"
#include "retarget/robot/robot_model.hpp"

namespace anim::retarget {
namespace {

const std::string kUnitree = std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/";
const std::string kDefault = std::string(ANIM_SOURCE_DIR) + "/config/robots/default_humanoid.urdf";

TEST(RobotModel, G1JointsInFileOrderWithLimits) {
  auto m = RobotModel::load_urdf_file(kUnitree + "g1_29dof.urdf");
  ASSERT_TRUE(m.ok()) << m.message();
  ASSERT_EQ(m->dof(), 29);
  EXPECT_EQ(m->links()[0].name, "pelvis");  // floating base, not "world"
  EXPECT_EQ(m->joints()[0].name, "left_hip_pitch_joint");
  EXPECT_EQ(m->joints()[3].name, "left_knee_joint");
  EXPECT_EQ(m->joints()[12].name, "waist_yaw_joint");
  EXPECT_EQ(m->joints()[28].name, "right_wrist_yaw_joint");
  const RobotJoint& knee = m->joints()[3];
  EXPECT_NEAR(knee.lower, -0.087267, 1e-9);
  EXPECT_NEAR(knee.upper, 2.8798, 1e-9);
  EXPECT_NEAR(knee.max_velocity, 20.0, 1e-9);
  EXPECT_NEAR(knee.max_effort, 139.0, 1e-9);
  EXPECT_TRUE(knee.axis.isApprox(Eigen::Vector3d::UnitY()));
  // Parents precede children.
  for (size_t i = 1; i < m->links().size(); ++i)
    EXPECT_LT(m->links()[i].parent, static_cast<int>(i));
}

TEST(RobotModel, H1AndDefaultLoad) {
  auto h1 = RobotModel::load_urdf_file(kUnitree + "h1.urdf");
  ASSERT_TRUE(h1.ok()) << h1.message();
  EXPECT_EQ(h1->dof(), 19);
  EXPECT_EQ(h1->joints()[0].name, "left_hip_yaw_joint");
  auto g23 = RobotModel::load_urdf_file(kUnitree + "g1_23dof.urdf");
  ASSERT_TRUE(g23.ok()) << g23.message();
  EXPECT_EQ(g23->dof(), 23);
  auto d = RobotModel::load_urdf_file(kDefault);
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_EQ(d->dof(), 24);
  for (const auto& j : d->joints()) {
    EXPECT_LT(j.lower, j.upper) << j.name;
    EXPECT_GT(j.max_velocity, 0) << j.name;
  }
}

// Our single-pass FK must agree with KDL's chain solver for random q on every leaf link.
void check_against_kdl(const std::string& path) {
  auto m = RobotModel::load_urdf_file(path);
  ASSERT_TRUE(m.ok()) << m.message();
  auto tree = make_kdl_tree(*m);
  ASSERT_TRUE(tree.ok()) << tree.message();
  std::mt19937 rng(7);
  std::vector<Eigen::Isometry3d> poses;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q(m->dof());
    for (int j = 0; j < m->dof(); ++j) {
      const auto& jt = m->joints()[static_cast<size_t>(j)];
      std::uniform_real_distribution<double> u(std::max(jt.lower, -3.0), std::min(jt.upper, 3.0));
      q[j] = u(rng);
    }
    m->forward_kinematics(Eigen::Isometry3d::Identity(), q, poses);
    for (size_t l = 1; l < m->links().size(); ++l) {
      KDL::Chain chain;
      ASSERT_TRUE(tree->getChain(m->links()[0].name, m->links()[l].name, chain));
      KDL::JntArray jq(chain.getNrOfJoints());
      unsigned k = 0;
      for (const auto& seg : chain.segments) {
        if (seg.getJoint().getType() == KDL::Joint::None) continue;
        jq(k++) = q[m->joint_index(seg.getJoint().getName())];
      }
      KDL::ChainFkSolverPos_recursive fk(chain);
      KDL::Frame f;
      ASSERT_GE(fk.JntToCart(jq, f), 0);
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(f.p(a), poses[l].translation()[a], 1e-9) << m->links()[l].name;
        for (int b = 0; b < 3; ++b)
          EXPECT_NEAR(f.M(a, b), poses[l].linear()(a, b), 1e-9) << m->links()[l].name;
      }
    }
  }
}

TEST(RobotModel, ForwardKinematicsMatchesKdlG1) { check_against_kdl(kUnitree + "g1_29dof.urdf"); }
TEST(RobotModel, ForwardKinematicsMatchesKdlH1) { check_against_kdl(kUnitree + "h1.urdf"); }
TEST(RobotModel, ForwardKinematicsMatchesKdlDefault) { check_against_kdl(kDefault); }

TEST(RobotModel, ClampToLimits) {
  auto m = RobotModel::load_urdf_file(kUnitree + "h1.urdf");
  ASSERT_TRUE(m.ok());
  Eigen::VectorXd q = Eigen::VectorXd::Constant(m->dof(), 10.0);
  m->clamp_to_limits(q);
  for (int j = 0; j < m->dof(); ++j) EXPECT_EQ(q[j], m->joints()[static_cast<size_t>(j)].upper);
}

TEST(RobotModel, BadInputIsAnError) {
  EXPECT_EQ(RobotModel::load_urdf_file("/nonexistent.urdf").status().code(), Errc::kNotFound);
  auto garbage = RobotModel::load_urdf_string("<robot name='x'><link", "garbage.urdf");
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.message().find("garbage.urdf"), std::string::npos);
  auto no_joints = RobotModel::load_urdf_string("<robot name='x'><link name='a'/></robot>", "nj");
  ASSERT_FALSE(no_joints.ok());
  EXPECT_NE(no_joints.message().find("no actuated joints"), std::string::npos);
  const std::string zero_axis =
      "<robot name='x'><link name='a'/><link name='b'/>"
      "<joint name='j' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 0 0'/>"
      "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>";
  auto za = RobotModel::load_urdf_string(zero_axis, "za");
  EXPECT_FALSE(za.ok());
}

}  // namespace
}  // namespace anim::retarget
