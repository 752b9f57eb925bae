#pragma once
// The Bandai joint set in a T-pose (our frame: facing +z, left = +x), with the static root: a
// rest pose whose bone rotations are known to be identities, without reading the dataset.
#include <Eigen/Core>
#include <string>

#include "runtime/skeleton/skeleton.hpp"

namespace anim::test {

inline skeleton::Skeleton tpose_skeleton() {
  skeleton::Skeleton s;
  const int root = s.add_joint("joint_Root", -1, {0, 0, 0});
  const int hips = s.add_joint("Hips", root, {0, 0.95, 0});
  const int spine = s.add_joint("Spine", hips, {0, 0.1, 0});
  const int chest = s.add_joint("Chest", spine, {0, 0.15, 0});
  const int neck = s.add_joint("Neck", chest, {0, 0.2, 0});
  s.add_joint("Head", neck, {0, 0.1, 0});
  for (int side : {1, -1}) {
    const std::string S = side > 0 ? "_L" : "_R";
    const int sh = s.add_joint("Shoulder" + S, chest, {side * 0.05, 0.15, 0});
    const int ua = s.add_joint("UpperArm" + S, sh, {side * 0.1, 0, 0});
    const int la = s.add_joint("LowerArm" + S, ua, {side * 0.25, 0, 0});
    s.add_joint("Hand" + S, la, {side * 0.22, 0, 0});
  }
  for (int side : {1, -1}) {
    const std::string S = side > 0 ? "_L" : "_R";
    const int ul = s.add_joint("UpperLeg" + S, hips, {side * 0.08, -0.05, 0});
    const int ll = s.add_joint("LowerLeg" + S, ul, {0, -0.42, 0});
    const int ft = s.add_joint("Foot" + S, ll, {0, -0.4, 0});
    s.add_joint("Toes" + S, ft, Eigen::Vector3d(0, -0.3, 1).normalized() * 0.12);
  }
  return s;
}

}  // namespace anim::test
