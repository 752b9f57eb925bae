// recover_from_ric parity with the HumanML3D pipeline on the shared sample clip.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "runtime/core/npy.hpp"
#include "runtime/skeleton/features.hpp"

namespace sk = anim::skeleton;

namespace {
const std::string kDir = std::string(ANIM_SHARED_DIR) + "/data/humanml3d-sample/";
}

TEST(HumanML3DParity, LayoutIs263) {
  const auto& L = sk::humanml3d_layout();
  EXPECT_EQ(L.dim, 263);
  EXPECT_EQ(L.num_joints, 22);
  EXPECT_EQ(L.ric.offset, 4);
  EXPECT_EQ(L.rot6d.offset, 67);
  EXPECT_EQ(L.local_vel.offset, 193);
  EXPECT_EQ(L.contacts.offset, 259);
  EXPECT_EQ(L.contacts.size, 4);
}

TEST(HumanML3DParity, RecoverMatchesNewJoints) {
  auto feats = anim::npy::read(kDir + "new_joint_vecs_012314.npy");
  auto joints = anim::npy::read(kDir + "new_joints_012314.npy");
  ASSERT_TRUE(feats.ok()) << feats.message();
  ASSERT_TRUE(joints.ok()) << joints.message();
  ASSERT_EQ(feats->shape, (std::vector<int64_t>{170, 263}));
  ASSERT_EQ(joints->shape, (std::vector<int64_t>{170, 22, 3}));
  const auto f = feats->to_float();
  const auto want = joints->to_float();
  auto got = sk::recover_positions(sk::humanml3d_layout(), f.data(), 170);
  ASSERT_TRUE(got.ok()) << got.message();
  ASSERT_EQ(got->size(), want.size());
  double max_err = 0;
  for (size_t i = 0; i < want.size(); ++i)
    max_err = std::max(max_err, double(std::abs((*got)[i] - want[i])));
  EXPECT_LT(max_err, 1e-5) << "max abs error " << max_err;
}

TEST(HumanML3DParity, NaNInputGivesErrorOrFiniteOutput) {
  auto feats = anim::npy::read(kDir + "new_joint_vecs_012314.npy");
  ASSERT_TRUE(feats.ok()) << feats.message();
  auto f = feats->to_float();
  f[5 * 263 + 0] = std::numeric_limits<float>::quiet_NaN();
  f[7 * 263 + 40] = std::numeric_limits<float>::infinity();
  f[9 * 263 + 2] = 1e30f;
  auto err = sk::recover_positions(sk::humanml3d_layout(), f.data(), 170);
  EXPECT_FALSE(err.ok());
  EXPECT_NE(err.message().find("frame 5"), std::string::npos) << err.message();
  auto ok =
      sk::recover_positions(sk::humanml3d_layout(), f.data(), 170, sk::NonFinitePolicy::kSanitize);
  ASSERT_TRUE(ok.ok()) << ok.message();
  for (float v : *ok) ASSERT_TRUE(std::isfinite(v));
}

TEST(HumanML3DParity, ZeroFramesAndNullAreHandled) {
  auto r = sk::recover_positions(sk::humanml3d_layout(), nullptr, 3);
  EXPECT_FALSE(r.ok());
  float dummy = 0;
  auto z = sk::recover_positions(sk::humanml3d_layout(), &dummy, 0);
  ASSERT_TRUE(z.ok());
  EXPECT_TRUE(z->empty());
}

TEST(HumanML3DParity, EncodeThenRecoverReproducesPositions) {
  // positions -> features (our encoder, rotations solved by IK) -> positions on the 22-joint
  // layout.
  auto joints = anim::npy::read(kDir + "new_joints_012314.npy");
  ASSERT_TRUE(joints.ok()) << joints.message();
  const auto p = joints->to_float();
  const auto& L = sk::humanml3d_layout();
  auto f = sk::encode(L, {p.data(), nullptr, 170});
  ASSERT_TRUE(f.ok()) << f.message();
  ASSERT_EQ(f->size(), 169u * 263u);
  auto rec = sk::recover_positions(L, f->data(), 169);
  ASSERT_TRUE(rec.ok()) << rec.message();
  // Expected: the input moved so frame 0 has its root above the origin and faces +z.
  auto P = [&](int j, int k) { return double(p[static_cast<size_t>(j * 3 + k)]); };
  const double ax = P(2, 0) - P(1, 0) + P(17, 0) - P(16, 0);
  const double az = P(2, 2) - P(1, 2) + P(17, 2) - P(16, 2);
  const double h = std::atan2(az, -ax), c = std::cos(-h), s = std::sin(-h);
  double err = 0;
  for (int64_t i = 0; i < 169 * 22; ++i) {
    const double x = p[static_cast<size_t>(i * 3)] - p[0], y = p[static_cast<size_t>(i * 3 + 1)],
                 z = p[static_cast<size_t>(i * 3 + 2)] - p[2];
    err = std::max(err, std::abs(c * x + s * z - (*rec)[static_cast<size_t>(i * 3)]));
    err = std::max(err, std::abs(y - (*rec)[static_cast<size_t>(i * 3 + 1)]));
    err = std::max(err, std::abs(-s * x + c * z - (*rec)[static_cast<size_t>(i * 3 + 2)]));
  }
  EXPECT_LT(err, 1e-5);
  // Foot contacts: a standing foot is marked in contact somewhere in the clip.
  double contacts = 0;
  for (int64_t k = 0; k < 169; ++k) contacts += (*f)[static_cast<size_t>(k * 263 + 259)];
  EXPECT_GT(contacts, 0);
}
