// The IK on synthetic, exactly reachable motion: a G1 trajectory is turned into "human" joints
// (its own link points, in the human frame) and must be recovered; bad input never breaks it.
#include <gtest/gtest.h>

#include <cmath>

#include "retarget/robot/quality.hpp"
#include "retarget/robot/retargeter.hpp"
#include "retarget/robot/stick_figure.hpp"

namespace anim::retarget {
namespace {

const char* kLinks[] = {"pelvis",
                        "left_knee_link",
                        "right_knee_link",
                        "left_ankle_roll_link",
                        "right_ankle_roll_link",
                        "left_elbow_link",
                        "right_elbow_link",
                        "left_wrist_yaw_link",
                        "right_wrist_yaw_link",
                        "torso_link"};

struct Fixture {
  RobotModel model;
  RetargetConfig cfg;
  std::vector<std::string> names;
};

Fixture make() {
  Fixture f;
  auto m = RobotModel::load_urdf_file(std::string(ANIM_SHARED_DIR) +
                                      "/data/robots/unitree/g1_29dof.urdf");
  EXPECT_TRUE(m.ok()) << m.message();
  f.model = *m;
  f.cfg.source = "synthetic";
  f.cfg.human_root = "pelvis";
  f.cfg.scale = 1.0;
  f.cfg.solver.iterations = 6;
  f.cfg.solver.regularization = 1e-3;
  for (const char* l : kLinks) {
    f.names.push_back(l);
    TaskConfig t;
    t.link = l;
    t.human = l;
    f.cfg.tasks.push_back(t);
  }
  return f;
}

// Human-frame joints = the robot's link origins for pose (base, q).
std::vector<double> human_from_robot(const RobotModel& m, const Eigen::Isometry3d& base,
                                     const Eigen::VectorXd& q) {
  std::vector<Eigen::Isometry3d> poses;
  m.forward_kinematics(base, q, poses);
  std::vector<double> h;
  for (const char* l : kLinks) {
    const Eigen::Vector3d p =
        robot_to_human_frame(poses[static_cast<size_t>(m.link_index(l))].translation());
    h.insert(h.end(), {p.x(), p.y(), p.z()});
  }
  return h;
}

Eigen::VectorXd pose_at(const RobotModel& m, double t) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.dof());
  q[m.joint_index("left_hip_pitch_joint")] = -0.4 * std::sin(t);
  q[m.joint_index("right_hip_pitch_joint")] = 0.4 * std::sin(t);
  q[m.joint_index("left_knee_joint")] = 0.6 + 0.4 * std::sin(t);
  q[m.joint_index("right_knee_joint")] = 0.6 - 0.4 * std::sin(t);
  q[m.joint_index("left_shoulder_pitch_joint")] = 0.5 * std::sin(t);
  q[m.joint_index("right_elbow_joint")] = 0.8 + 0.3 * std::cos(t);
  return q;
}

TEST(RetargetSolver, RecoversReachableMotion) {
  Fixture f = make();
  auto r = Retargeter::create(f.model, f.cfg, f.names);
  ASSERT_TRUE(r.ok()) << r.message();
  QualityAccumulator acc;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  for (int k = 0; k < 90; ++k) {
    const double t = k / 30.0 * 2.0;
    base.translation() = Eigen::Vector3d(0.3 * t, 0.0, 0.75);
    base.linear() = Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const auto h = human_from_robot(f.model, base, pose_at(f.model, t));
    auto s = (*r)->step(h.data());
    ASSERT_TRUE(s.ok()) << s.message();
    acc.add(**r, *s);
    ASSERT_TRUE(s->q.allFinite());
    ASSERT_TRUE(s->qd.allFinite());
  }
  const QualityReport q = acc.finish(30.0);
  EXPECT_LT(q.mean_position_error, 0.01) << format_report(q);
  EXPECT_LT(q.task_jerk_ratio, 1.1) << format_report(q);
}

TEST(RetargetSolver, RejectsNonFiniteInputAndKeepsState) {
  Fixture f = make();
  auto r = Retargeter::create(f.model, f.cfg, f.names);
  ASSERT_TRUE(r.ok());
  const auto h = human_from_robot(f.model, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.75)),
                                  pose_at(f.model, 0.3));
  auto a = (*r)->step(h.data());
  ASSERT_TRUE(a.ok());
  auto bad = h;
  bad[4] = std::nan("");
  auto b = (*r)->step(bad.data());
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), Errc::kInvalidArgument);
  auto c = (*r)->step(h.data());
  ASSERT_TRUE(c.ok());
  EXPECT_LT((c->q - a->q).cwiseAbs().maxCoeff(), 1e-3);  // same target: stays put
}

TEST(RetargetSolver, StepIntoStateMatchesReturningStep) {
  Fixture f = make();
  auto a = Retargeter::create(f.model, f.cfg, f.names);
  auto b = Retargeter::create(f.model, f.cfg, f.names);
  ASSERT_TRUE(a.ok() && b.ok());
  RobotState into;
  for (int k = 0; k < 20; ++k) {
    const auto h = human_from_robot(f.model, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.75)),
                                    pose_at(f.model, k * 0.1));
    auto s = (*a)->step(h.data());
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*b)->step(h.data(), into).is_ok());
    EXPECT_EQ(s->q, into.q);
    EXPECT_EQ(s->qd, into.qd);
    EXPECT_EQ(s->root_position, into.root_position);
    EXPECT_EQ(s->root_orientation.coeffs(), into.root_orientation.coeffs());
  }
  // A rejected frame leaves the caller's state as the last good frame left it.
  const RobotState before = into;
  std::vector<double> bad(f.names.size() * 3, std::nan(""));
  EXPECT_EQ((*b)->step(bad.data(), into).code(), Errc::kInvalidArgument);
  EXPECT_EQ(into.q, before.q);
  EXPECT_EQ(into.qd, before.qd);
}

TEST(RetargetSolver, AbsurdTargetsStayWithinLimits) {
  Fixture f = make();
  auto r = Retargeter::create(f.model, f.cfg, f.names);
  ASSERT_TRUE(r.ok());
  std::vector<double> h(f.names.size() * 3);
  for (size_t i = 0; i < h.size(); ++i) h[i] = (i % 2 ? 1e3 : -1e3) * static_cast<double>(i % 7);
  for (int k = 0; k < 5; ++k) {
    auto s = (*r)->step(h.data());
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE(s->q.allFinite());
    for (int j = 0; j < f.model.dof(); ++j) {
      EXPECT_GE(s->q[j], f.model.joints()[static_cast<size_t>(j)].lower);
      EXPECT_LE(s->q[j], f.model.joints()[static_cast<size_t>(j)].upper);
    }
  }
}

TEST(RetargetSolver, ResetIsDeterministicAndStickFigureMatchesFk) {
  Fixture f = make();
  auto r = Retargeter::create(f.model, f.cfg, f.names);
  ASSERT_TRUE(r.ok());
  std::vector<float> frames;
  for (int k = 0; k < 10; ++k) {
    const auto h = human_from_robot(f.model, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.75)),
                                    pose_at(f.model, k * 0.1));
    frames.insert(frames.end(), h.begin(), h.end());
  }
  auto t1 = retarget_trajectory(**r, frames.data(), 10);
  auto t2 = retarget_trajectory(**r, frames.data(), 10);
  ASSERT_TRUE(t1.ok() && t2.ok());
  EXPECT_EQ(t1->q, t2->q);
  EXPECT_EQ(t1->q.size(), static_cast<size_t>(10 * f.model.dof()));
  // Central-difference velocities.
  const int n = f.model.dof();
  for (int j = 0; j < n; ++j)
    EXPECT_NEAR(
        t1->qd[static_cast<size_t>(5 * n + j)],
        (t1->q[static_cast<size_t>(6 * n + j)] - t1->q[static_cast<size_t>(4 * n + j)]) * 15.0,
        1e-9);
  const StickFigure sf = robot_stick_figure(f.model, t1->states, /*human_frame=*/true);
  ASSERT_EQ(sf.frames, 10);
  ASSERT_EQ(sf.names.size(), f.model.links().size());
  std::vector<Eigen::Isometry3d> poses;
  (*r)->link_poses(t1->states[3], poses);
  const size_t L = sf.names.size();
  const int knee = f.model.link_index("left_knee_link");
  const Eigen::Vector3d p = robot_to_human_frame(poses[static_cast<size_t>(knee)].translation());
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(sf.positions[(3 * L + static_cast<size_t>(knee)) * 3 + static_cast<size_t>(a)],
                p[a], 1e-5);
}

TEST(RetargetSolver, FrameConversionIsARotation) {
  const Eigen::Vector3d h(1, 2, 3);  // x left, y up, z forward
  const Eigen::Vector3d r = human_to_robot_frame(h);
  EXPECT_EQ(r, Eigen::Vector3d(3, 1, 2));  // x forward, y left, z up
  EXPECT_EQ(robot_to_human_frame(r), h);
}

}  // namespace
}  // namespace anim::retarget
