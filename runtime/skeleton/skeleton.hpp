#pragma once
// Skeleton description shared by the BVH importer, the feature encoder, the renderer and the
// retargeter. Joints are stored parents-first (parents[i] < i), so forward kinematics is a single
// pass in index order.
#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::skeleton {

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;              // -1 for the root; parents[i] < i
  std::vector<Eigen::Vector3d> offsets;  // rest translation relative to the parent, metres
  // Optional BVH "End Site" offset per joint (metres); has_end_site[i] says whether one exists.
  std::vector<Eigen::Vector3d> end_sites;
  std::vector<bool> has_end_site;

  int num_joints() const { return static_cast<int>(names.size()); }
  // -1 when absent. Exact, case-sensitive match.
  int index_of(std::string_view name) const;
  std::vector<std::vector<int>> children() const;
  // Checks sizes agree, parents are earlier joints, exactly one root, names unique, finite offsets.
  Status validate() const;
  // Adds a joint (parent must already exist or be -1); returns its index.
  int add_joint(std::string name, int parent, const Eigen::Vector3d& offset);
  // A copy without the joints in `drop` (their children are re-parented to the dropped joint's
  // parent and their offsets composed with it). Used to drop Bandai's static joint_Root.
  Skeleton without_joints(const std::vector<int>& drop) const;
};

// The 22-joint SMPL subset used by HumanML3D (names pelvis, left_hip, ... in SMPL order, parents
// as in the HumanML3D kinematic chains). Offsets are the unit `t2m_raw_offsets` directions scaled
// by nominal bone lengths; only topology and names matter for decoding.
Skeleton humanml3d_skeleton();

}  // namespace anim::skeleton
