// Skeleton description helpers.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/skeleton/skeleton.hpp"

namespace sk = anim::skeleton;

TEST(Skeleton, ValidateCatchesBadDescriptions) {
  sk::Skeleton s;
  EXPECT_FALSE(s.validate().is_ok());  // empty
  s.add_joint("root", -1, Eigen::Vector3d::Zero());
  s.add_joint("a", 0, Eigen::Vector3d(0, 1, 0));
  EXPECT_TRUE(s.validate().is_ok()) << s.validate().message();
  sk::Skeleton dup = s;
  dup.add_joint("a", 1, Eigen::Vector3d::Zero());
  EXPECT_NE(dup.validate().message().find("duplicate"), std::string::npos);
  sk::Skeleton fwd = s;
  fwd.parents[1] = 1;  // not an earlier joint
  EXPECT_FALSE(fwd.validate().is_ok());
  sk::Skeleton two_roots = s;
  two_roots.add_joint("r2", -1, Eigen::Vector3d::Zero());
  EXPECT_FALSE(two_roots.validate().is_ok());
  sk::Skeleton nan = s;
  nan.offsets[1].x() = std::nan("");
  EXPECT_FALSE(nan.validate().is_ok());
}

TEST(Skeleton, WithoutJointsReparentsAndComposesOffsets) {
  sk::Skeleton s;
  s.add_joint("ground", -1, Eigen::Vector3d(0, 0, 0));
  s.add_joint("hips", 0, Eigen::Vector3d(0, 1, 0));
  s.add_joint("spine", 1, Eigen::Vector3d(0, 0.2, 0));
  s.add_joint("leg", 1, Eigen::Vector3d(0.1, -0.1, 0));
  const sk::Skeleton d = s.without_joints({0});
  ASSERT_EQ(d.num_joints(), 3);
  EXPECT_EQ(d.names[0], "hips");
  EXPECT_EQ(d.parents, (std::vector<int>{-1, 0, 0}));
  EXPECT_TRUE(d.offsets[0].isApprox(Eigen::Vector3d(0, 1, 0)));
  const sk::Skeleton mid = s.without_joints({1});
  EXPECT_EQ(mid.parents, (std::vector<int>{-1, 0, 0}));
  EXPECT_TRUE(mid.offsets[1].isApprox(Eigen::Vector3d(0, 1.2, 0)));
  EXPECT_EQ(s.children()[1], (std::vector<int>{2, 3}));
}

TEST(Skeleton, HumanML3DTopology) {
  const sk::Skeleton s = sk::humanml3d_skeleton();
  ASSERT_TRUE(s.validate().is_ok()) << s.validate().message();
  EXPECT_EQ(s.num_joints(), 22);
  const std::vector<int> parents = {-1, 0, 0, 0, 1,  2,  3,  4,  5,  6,  7,
                                    8,  9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
  EXPECT_EQ(s.parents, parents);
  EXPECT_EQ(s.index_of("left_foot"), 10);
}
