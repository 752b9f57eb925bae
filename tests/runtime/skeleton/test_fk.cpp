// Forward kinematics against positions computed by hand for bvh_test_data.hpp.
#include <gtest/gtest.h>

#include "bvh_test_data.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace sk = anim::skeleton;

namespace {

void expect_pos(const std::vector<float>& p, int frame, int joint, double x, double y, double z) {
  const size_t o = (static_cast<size_t>(frame) * 4 + static_cast<size_t>(joint)) * 3;
  EXPECT_NEAR(p[o + 0], x, 1e-6) << "frame " << frame << " joint " << joint << " x";
  EXPECT_NEAR(p[o + 1], y, 1e-6) << "frame " << frame << " joint " << joint << " y";
  EXPECT_NEAR(p[o + 2], z, 1e-6) << "frame " << frame << " joint " << joint << " z";
}

}  // namespace

TEST(ForwardKinematics, HandComputedPositions) {
  auto m = sk::parse_bvh(anim::test::kTinyBvh, "tiny.bvh", 0.01);
  ASSERT_TRUE(m.ok()) << m.message();
  ASSERT_EQ(m->num_joints(), 4);
  ASSERT_EQ(m->frames, 3);
  const auto p = sk::world_positions(*m);
  ASSERT_EQ(p.size(), 3u * 4u * 3u);
  // Frame 0: identity rotations, root translated by (100, 200, 300) cm.
  expect_pos(p, 0, 0, 1.0, 2.0, 3.0);
  expect_pos(p, 0, 1, 1.0, 2.1, 3.0);
  expect_pos(p, 0, 2, 1.05, 2.1, 3.0);
  expect_pos(p, 0, 3, 1.0, 1.96, 3.0);
  // Frame 1: root Rz(90): Chest offset (0,10,0) -> (-10,0,0). Chest Ry(90) on top:
  // Arm offset (5,0,0) -> Ry(90): (0,0,-5) -> Rz(90): (0,0,-5). Tail position channel (1,-4,0)
  // -> Rz(90): (4,1,0).
  expect_pos(p, 1, 0, 0, 0, 0);
  expect_pos(p, 1, 1, -0.10, 0, 0);
  expect_pos(p, 1, 2, -0.10, 0, -0.05);
  expect_pos(p, 1, 3, 0.04, 0.01, 0);
  // Frame 2: root "Zrotation Xrotation Yrotation" = Rz(90) * Rx(90) (order matters):
  // (0,10,0) -> Rx: (0,0,10) -> Rz: (0,0,10). Arm (5,0,0) -> Rx: same -> Rz: (0,5,0).
  // Tail (0,-4,2) -> Rx(90): (0,-2,-4) -> Rz(90): (2,0,-4).
  expect_pos(p, 2, 1, 0, 0, 0.10);
  expect_pos(p, 2, 2, 0, 0.05, 0.10);
  expect_pos(p, 2, 3, 0.02, 0, -0.04);
}

TEST(ForwardKinematics, ScaleMultipliesFileUnits) {
  auto m = sk::parse_bvh(anim::test::kTinyBvh, "tiny.bvh", 1.0);
  ASSERT_TRUE(m.ok()) << m.message();
  const auto p = sk::world_positions(*m);
  EXPECT_NEAR(p[3 * 2 + 0], 105.0, 1e-4);  // frame 0, Arm x in file units
}

TEST(ForwardKinematics, WorldRotationsComposeParentFirst) {
  auto m = sk::parse_bvh(anim::test::kTinyBvh, "tiny.bvh", 0.01);
  ASSERT_TRUE(m.ok()) << m.message();
  std::vector<Eigen::Vector3d> wp;
  std::vector<Eigen::Quaterniond> wr;
  sk::forward_kinematics(*m, &wp, &wr);
  ASSERT_EQ(wr.size(), 12u);
  // Frame 1 Arm world rotation = Rz(90) * Ry(90): maps x to (0,0,-1).
  const Eigen::Vector3d x = wr[4 + 2] * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x.x(), 0, 1e-9);
  EXPECT_NEAR(x.y(), 0, 1e-9);
  EXPECT_NEAR(x.z(), -1, 1e-9);
}
