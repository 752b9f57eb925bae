// Avatar bone rotations: a T-pose gives identities, body rotations land on Hips only, the bones
// of a real clip point where the human's bones point (from positions and from rotations), and the
// Unity conversion is a consistent mirror.
#include <gtest/gtest.h>

#include <cmath>

#include "retarget/avatar/avatar.hpp"
#include "tests/retarget/robot/bandai_clip.hpp"
#include "tests/support/tpose_skeleton.hpp"

namespace anim::avatar {
namespace {

using test::tpose_skeleton;

std::vector<float> rest_positions(const skeleton::Skeleton& s, const Eigen::Matrix3d& R) {
  std::vector<Eigen::Vector3d> p(static_cast<size_t>(s.num_joints()));
  std::vector<float> out;
  for (int j = 0; j < s.num_joints(); ++j) {
    const int par = s.parents[static_cast<size_t>(j)];
    p[static_cast<size_t>(j)] = (par < 0 ? Eigen::Vector3d::Zero() : p[static_cast<size_t>(par)]) +
                                s.offsets[static_cast<size_t>(j)];
    const Eigen::Vector3d q = R * p[static_cast<size_t>(j)];
    out.insert(out.end(),
               {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())});
  }
  return out;
}

TEST(Avatar, TPoseIsIdentity) {
  const auto s = tpose_skeleton();
  auto r = AvatarRetargeter::create(s);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->num_bones(), 21);
  EXPECT_EQ(r->bone_names()[0], "Hips");
  EXPECT_EQ(r->bone_names()[6], "LeftUpperArm");
  AvatarPose pose;
  ASSERT_TRUE(
      r->from_positions(rest_positions(s, Eigen::Matrix3d::Identity()).data(), pose).is_ok());
  for (int b = 0; b < r->num_bones(); ++b)
    EXPECT_LT(pose.local_rotations[static_cast<size_t>(b)].angularDistance(
                  Eigen::Quaterniond::Identity()),
              1e-5)
        << r->bone_names()[static_cast<size_t>(b)];
  EXPECT_NEAR(pose.hips_position.y(), 0.95, 1e-6);
  // Left upper arm hangs off the shoulder toward the avatar's left: -x in Unity.
  EXPECT_NEAR(pose.local_positions[7].x(), -0.25, 1e-6);  // LeftLowerArm offset from LeftUpperArm
}

TEST(Avatar, BodyYawGoesToHipsOnly) {
  const auto s = tpose_skeleton();
  auto r = AvatarRetargeter::create(s);
  ASSERT_TRUE(r.ok());
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();
  AvatarPose pose;
  ASSERT_TRUE(r->from_positions(rest_positions(s, yaw).data(), pose).is_ok());
  const Eigen::Quaterniond expect_unity = to_unity(Eigen::Quaterniond(yaw));
  EXPECT_LT(pose.local_rotations[0].angularDistance(expect_unity), 1e-5);
  EXPECT_NEAR(expect_unity.y(), -std::sin(0.35), 1e-9);  // mirrored: left-handed yaw sign flips
  for (int b = 1; b < r->num_bones(); ++b)
    EXPECT_LT(pose.local_rotations[static_cast<size_t>(b)].angularDistance(
                  Eigen::Quaterniond::Identity()),
              1e-5)
        << r->bone_names()[static_cast<size_t>(b)];
}

TEST(Avatar, UnityConversionIsAConsistentMirror) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()));
  const Eigen::Vector3d v(0.2, -0.7, 1.3);
  EXPECT_TRUE(to_unity(Eigen::Vector3d(q * v)).isApprox(to_unity(q) * to_unity(v), 1e-12));
  EXPECT_TRUE(to_unity(to_unity(v)).isApprox(v));
  EXPECT_EQ(to_unity(Eigen::Vector3d(1, 2, 3)), Eigen::Vector3d(-1, 2, 3));
}

TEST(Avatar, MissingJointIsAnError) {
  skeleton::Skeleton s;
  s.add_joint("Hips", -1, {0, 1, 0});
  auto r = AvatarRetargeter::create(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("Spine"), std::string::npos) << r.message();
  auto ok = AvatarRetargeter::create(tpose_skeleton());
  ASSERT_TRUE(ok.ok());
  std::vector<float> bad(static_cast<size_t>(ok->num_joints()) * 3, 0.f);
  bad[5] = std::nanf("");
  AvatarPose p;
  EXPECT_FALSE(ok->from_positions(bad.data(), p).is_ok());
}

// On real mocap, each bone's world rotation carries its T-pose direction onto the human bone
// direction, whether computed from positions or from the BVH's local rotations.
TEST(Avatar, RealClipBoneDirectionsMatch) {
  test::Clip clip;
  ASSERT_TRUE(test::load_bandai("dataset-1_bye_active_001", clip));
  auto r = AvatarRetargeter::create(clip.motion.skeleton);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto bones = bandai_bone_map();
  const auto& sk = clip.motion.skeleton;
  const int J = sk.num_joints();
  double worst_pos = 0, worst_rot = 0, worst_agree = 0;
  for (int f = 0; f < clip.frames; f += 7) {
    AvatarPose a, b;
    ASSERT_TRUE(
        r->from_positions(clip.positions.data() + static_cast<size_t>(f) * J * 3, a).is_ok());
    ASSERT_TRUE(r->from_rotations(&clip.motion.rotations[static_cast<size_t>(f) * J],
                                  &clip.motion.translations[static_cast<size_t>(f) * J], b)
                    .is_ok());
    for (size_t i = 0; i < bones.size(); ++i) {
      if (bones[i].child.empty()) continue;
      const int j = sk.index_of(bones[i].joint), c = sk.index_of(bones[i].child);
      const float* P = clip.positions.data() + static_cast<size_t>(f) * J * 3;
      const Eigen::Vector3d d =
          to_unity(Eigen::Vector3d(P[3 * c] - P[3 * j], P[3 * c + 1] - P[3 * j + 1],
                                   P[3 * c + 2] - P[3 * j + 2]))
              .normalized();
      const Eigen::Vector3d t = to_unity(bones[i].tpose_dir.normalized());
      worst_pos = std::max(worst_pos, ((a.world_rotations[i] * t) - d).norm());
      worst_rot = std::max(worst_rot, ((b.world_rotations[i] * t) - d).norm());
      if (bones[i].name == "Hips")  // its left reference (the hip joints) is rigid with it
        worst_agree =
            std::max(worst_agree, a.world_rotations[i].angularDistance(b.world_rotations[i]));
    }
    EXPECT_LT((a.hips_position - b.hips_position).norm(), 1e-6);
  }
  EXPECT_LT(worst_pos, 1e-6);
  EXPECT_LT(worst_rot, 1e-4);  // float32 positions vs double FK
  EXPECT_LT(worst_agree, 1e-3);
}

}  // namespace
}  // namespace anim::avatar
