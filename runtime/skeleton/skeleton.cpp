#include "runtime/skeleton/skeleton.hpp"

#include <algorithm>
#include <set>

namespace anim::skeleton {

int Skeleton::index_of(std::string_view name) const {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::vector<int>> Skeleton::children() const {
  std::vector<std::vector<int>> out(names.size());
  for (size_t i = 0; i < parents.size(); ++i) {
    if (parents[i] >= 0 && static_cast<size_t>(parents[i]) < out.size()) {
      out[static_cast<size_t>(parents[i])].push_back(static_cast<int>(i));
    }
  }
  return out;
}

Status Skeleton::validate() const {
  const size_t n = names.size();
  if (n == 0) return error(Errc::kInvalidArgument, "skeleton has no joints");
  if (parents.size() != n || offsets.size() != n) {
    return error(Errc::kInvalidArgument, "skeleton: names/parents/offsets sizes differ");
  }
  if (!end_sites.empty() && (end_sites.size() != n || has_end_site.size() != n)) {
    return error(Errc::kInvalidArgument, "skeleton: end_sites/has_end_site sizes differ");
  }
  int roots = 0;
  std::set<std::string> seen;
  for (size_t i = 0; i < n; ++i) {
    if (parents[i] == -1) {
      ++roots;
    } else if (parents[i] < 0 || static_cast<size_t>(parents[i]) >= i) {
      return error(Errc::kInvalidArgument, "skeleton: joint '" + names[i] + "' has parent " +
                                               std::to_string(parents[i]) +
                                               " (must be an earlier joint)");
    }
    if (!seen.insert(names[i]).second) {
      return error(Errc::kInvalidArgument, "skeleton: duplicate joint name '" + names[i] + "'");
    }
    if (!offsets[i].allFinite()) {
      return error(Errc::kInvalidArgument, "skeleton: joint '" + names[i] + "' offset not finite");
    }
  }
  if (roots != 1 || parents[0] != -1) {
    return error(Errc::kInvalidArgument,
                 "skeleton: expected exactly one root at index 0, found " + std::to_string(roots));
  }
  return Status::ok();
}

int Skeleton::add_joint(std::string name, int parent, const Eigen::Vector3d& offset) {
  names.push_back(std::move(name));
  parents.push_back(parent);
  offsets.push_back(offset);
  end_sites.emplace_back(Eigen::Vector3d::Zero());
  has_end_site.push_back(false);
  return static_cast<int>(names.size()) - 1;
}

Skeleton Skeleton::without_joints(const std::vector<int>& drop) const {
  const int n = num_joints();
  std::vector<bool> dropped(static_cast<size_t>(n), false);
  for (int d : drop) {
    if (d >= 0 && d < n) dropped[static_cast<size_t>(d)] = true;
  }
  // new_index[i] for kept joints; composed offsets follow dropped ancestors (rest pose only).
  std::vector<int> new_index(static_cast<size_t>(n), -1);
  Skeleton out;
  for (int i = 0; i < n; ++i) {
    if (dropped[static_cast<size_t>(i)]) continue;
    Eigen::Vector3d off = offsets[static_cast<size_t>(i)];
    int p = parents[static_cast<size_t>(i)];
    while (p >= 0 && dropped[static_cast<size_t>(p)]) {
      off += offsets[static_cast<size_t>(p)];
      p = parents[static_cast<size_t>(p)];
    }
    const int np = p >= 0 ? new_index[static_cast<size_t>(p)] : -1;
    new_index[static_cast<size_t>(i)] = out.add_joint(names[static_cast<size_t>(i)], np, off);
    if (has_end_site.size() == static_cast<size_t>(n) && has_end_site[static_cast<size_t>(i)]) {
      out.has_end_site.back() = true;
      out.end_sites.back() = end_sites[static_cast<size_t>(i)];
    }
  }
  return out;
}

Skeleton humanml3d_skeleton() {
  // SMPL joint order; parents from the HumanML3D kinematic chains; directions t2m_raw_offsets.
  struct J {
    const char* name;
    int parent;
    double x, y, z, len;
  };
  static const J kJoints[] = {
      {"pelvis", -1, 0, 0, 0, 0.0},
      {"left_hip", 0, 1, 0, 0, 0.06},
      {"right_hip", 0, -1, 0, 0, 0.06},
      {"spine1", 0, 0, 1, 0, 0.11},
      {"left_knee", 1, 0, -1, 0, 0.38},
      {"right_knee", 2, 0, -1, 0, 0.38},
      {"spine2", 3, 0, 1, 0, 0.13},
      {"left_ankle", 4, 0, -1, 0, 0.40},
      {"right_ankle", 5, 0, -1, 0, 0.40},
      {"spine3", 6, 0, 1, 0, 0.05},
      {"left_foot", 7, 0, 0, 1, 0.13},
      {"right_foot", 8, 0, 0, 1, 0.13},
      {"neck", 9, 0, 1, 0, 0.21},
      {"left_collar", 9, 1, 0, 0, 0.08},
      {"right_collar", 9, -1, 0, 0, 0.08},
      {"head", 12, 0, 0, 1, 0.09},
      {"left_shoulder", 13, 0, -1, 0, 0.10},
      {"right_shoulder", 14, 0, -1, 0, 0.10},
      {"left_elbow", 16, 0, -1, 0, 0.26},
      {"right_elbow", 17, 0, -1, 0, 0.26},
      {"left_wrist", 18, 0, -1, 0, 0.25},
      {"right_wrist", 19, 0, -1, 0, 0.25},
  };
  Skeleton s;
  for (const J& j : kJoints) s.add_joint(j.name, j.parent, Eigen::Vector3d(j.x, j.y, j.z) * j.len);
  return s;
}

}  // namespace anim::skeleton
