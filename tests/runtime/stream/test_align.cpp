#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "runtime/stream/align.hpp"

using namespace anim::stream;

TEST(Align, RecoversYawAndTranslation) {
  std::vector<float> local = {0, 1, 0, 0.3f, 1.2f, 0.1f, -0.2f, 0.5f, 0.4f, 0.1f, 0.9f, -0.3f};
  GroundTransform truth;
  truth.yaw = 2.1f;
  truth.t = {3.5f, -1.25f};
  std::vector<float> global(local.size());
  truth.apply(local.data(), global.data(), 4);
  float rms = 1;
  const GroundTransform g = fit_ground_transform(local.data(), global.data(), 4, &rms);
  EXPECT_NEAR(g.yaw, 2.1f, 1e-5);
  EXPECT_NEAR(g.t[0], 3.5f, 1e-5);
  EXPECT_NEAR(g.t[1], -1.25f, 1e-5);
  EXPECT_LT(rms, 1e-5);
}

TEST(Align, HeadingFollowsTheHips) {
  // Facing +z: left hip at +x. Rotating the body by yaw rotates the heading by yaw.
  std::vector<float> j = {0.1f, 1, 0, -0.1f, 1, 0};
  EXPECT_NEAR(heading_from_joints(j.data(), 0, 1, -1, -1), 0.f, 1e-6);
  GroundTransform r;
  r.yaw = 0.7f;
  std::vector<float> k(6);
  r.apply(j.data(), k.data(), 2);
  EXPECT_NEAR(heading_from_joints(k.data(), 0, 1, -1, -1), 0.7f, 1e-5);
  const auto q = yaw_quaternion(0.7f);
  EXPECT_NEAR(q[1], std::sin(0.35f), 1e-6);
  EXPECT_NEAR(q[3], std::cos(0.35f), 1e-6);
}
