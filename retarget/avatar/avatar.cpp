#include "retarget/avatar/avatar.hpp"

#include <cmath>

#include "runtime/skeleton/fk.hpp"

namespace anim::avatar {

Eigen::Vector3d to_unity(const Eigen::Vector3d& p) { return {-p.x(), p.y(), p.z()}; }

Eigen::Quaterniond to_unity(const Eigen::Quaterniond& q) {
  // Mirroring x keeps the angle and maps the axis to det(M) * M * axis = (ax, -ay, -az).
  return Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
}

std::vector<BoneSpec> bandai_bone_map() {
  const Eigen::Vector3d up(0, 1, 0), down(0, -1, 0), left(1, 0, 0), right(-1, 0, 0);
  // Foot -> toes in a VRM T-pose points forward and somewhat down.
  const Eigen::Vector3d toe = Eigen::Vector3d(0, -0.3, 1).normalized();
  std::vector<BoneSpec> b = {
      {"Hips", "Hips", "Spine", "", up, "UpperLeg_R", "UpperLeg_L"},
      {"Spine", "Spine", "Chest", "Hips", up, "UpperArm_R", "UpperArm_L"},
      {"Chest", "Chest", "Neck", "Spine", up, "UpperArm_R", "UpperArm_L"},
      {"Neck", "Neck", "Head", "Chest", up, "", ""},
      {"Head", "Head", "", "Neck", up, "", ""},
      {"LeftShoulder", "Shoulder_L", "UpperArm_L", "Chest", left, "", ""},
      {"LeftUpperArm", "UpperArm_L", "LowerArm_L", "LeftShoulder", left, "", ""},
      {"LeftLowerArm", "LowerArm_L", "Hand_L", "LeftUpperArm", left, "", ""},
      {"LeftHand", "Hand_L", "", "LeftLowerArm", left, "", ""},
      {"RightShoulder", "Shoulder_R", "UpperArm_R", "Chest", right, "", ""},
      {"RightUpperArm", "UpperArm_R", "LowerArm_R", "RightShoulder", right, "", ""},
      {"RightLowerArm", "LowerArm_R", "Hand_R", "RightUpperArm", right, "", ""},
      {"RightHand", "Hand_R", "", "RightLowerArm", right, "", ""},
      {"LeftUpperLeg", "UpperLeg_L", "LowerLeg_L", "Hips", down, "", ""},
      {"LeftLowerLeg", "LowerLeg_L", "Foot_L", "LeftUpperLeg", down, "", ""},
      {"LeftFoot", "Foot_L", "Toes_L", "LeftLowerLeg", toe, "", ""},
      {"LeftToes", "Toes_L", "", "LeftFoot", toe, "", ""},
      {"RightUpperLeg", "UpperLeg_R", "LowerLeg_R", "Hips", down, "", ""},
      {"RightLowerLeg", "LowerLeg_R", "Foot_R", "RightUpperLeg", down, "", ""},
      {"RightFoot", "Foot_R", "Toes_R", "RightLowerLeg", toe, "", ""},
      {"RightToes", "Toes_R", "", "RightFoot", toe, "", ""},
  };
  return b;
}

Result<AvatarRetargeter> AvatarRetargeter::create(const skeleton::Skeleton& skel,
                                                  std::vector<BoneSpec> bones) {
  AvatarRetargeter r;
  r.skel_ = skel;
  r.num_joints_ = skel.num_joints();
  for (size_t i = 0; i < bones.size(); ++i) {
    const BoneSpec& s = bones[i];
    Bound b;
    auto joint = [&](const std::string& n, int& out, const char* what) -> Status {
      if (n.empty()) return Status::ok();
      out = skel.index_of(n);
      if (out < 0)
        return error(Errc::kNotFound, "avatar bone '" + s.name + "': " + what + " joint '" + n +
                                          "' is not in the skeleton");
      return Status::ok();
    };
    if (auto st = joint(s.joint, b.joint, "source"); !st) return st;
    if (b.joint < 0)
      return error(Errc::kInvalidArgument, "avatar bone '" + s.name + "' has no joint");
    if (auto st = joint(s.child, b.child, "child"); !st) return st;
    if (auto st = joint(s.left_from, b.left_from, "left_from"); !st) return st;
    if (auto st = joint(s.left_to, b.left_to, "left_to"); !st) return st;
    if (!s.parent.empty()) {
      for (size_t k = 0; k < i; ++k)
        if (r.names_[k] == s.parent) b.parent = static_cast<int>(k);
      if (b.parent < 0)
        return error(Errc::kInvalidArgument, "avatar bone '" + s.name + "': parent '" + s.parent +
                                                 "' must be listed before it");
    } else if (i != 0) {
      return error(Errc::kInvalidArgument, "avatar bone '" + s.name +
                                               "' has no parent; only the "
                                               "first bone may be the root");
    }
    if (!(s.tpose_dir.norm() > 1e-9))
      return error(Errc::kInvalidArgument, "avatar bone '" + s.name + "': zero T-pose direction");
    b.tpose_dir = s.tpose_dir.normalized();
    r.names_.push_back(s.name);
    r.bones_.push_back(b);
  }
  // The skeleton's rest pose seen as an avatar pose gives the constant T-pose -> rest correction
  // used by from_rotations().
  std::vector<Eigen::Vector3d> rest(static_cast<size_t>(r.num_joints_));
  for (int j = 0; j < r.num_joints_; ++j) {
    const int p = skel.parents[static_cast<size_t>(j)];
    rest[static_cast<size_t>(j)] =
        (p < 0 ? Eigen::Vector3d::Zero() : rest[static_cast<size_t>(p)]) +
        skel.offsets[static_cast<size_t>(j)];
  }
  r.world_from_positions(rest, r.rest_correction_);
  return r;
}

namespace {
// Rotation taking the orthonormal frame (a0, b0) onto (a1, b1); a is matched exactly, b after
// orthogonalisation. Falls back to the minimal rotation a0 -> a1 if b is degenerate.
Eigen::Matrix3d frame_rotation(const Eigen::Vector3d& a0, const Eigen::Vector3d& b0,
                               const Eigen::Vector3d& a1, const Eigen::Vector3d& b1) {
  auto frame = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b, Eigen::Matrix3d& f) {
    const Eigen::Vector3d x = a.normalized();
    Eigen::Vector3d y = b - b.dot(x) * x;
    if (!(y.norm() > 1e-6)) return false;
    y.normalize();
    f.col(0) = x;
    f.col(1) = y;
    f.col(2) = x.cross(y);
    return true;
  };
  Eigen::Matrix3d f0, f1;
  if (!frame(a0, b0, f0) || !frame(a1, b1, f1))
    return Eigen::Quaterniond::FromTwoVectors(a0, a1).toRotationMatrix();
  return f1 * f0.transpose();
}
}  // namespace

void AvatarRetargeter::world_from_positions(const std::vector<Eigen::Vector3d>& p,
                                            std::vector<Eigen::Matrix3d>& rot) const {
  rot.resize(bones_.size());
  for (size_t i = 0; i < bones_.size(); ++i) {
    const Bound& b = bones_[i];
    const Eigen::Matrix3d parent =
        b.parent < 0 ? Eigen::Matrix3d::Identity() : rot[static_cast<size_t>(b.parent)];
    if (b.child < 0) {
      rot[i] = parent;
      continue;
    }
    const Eigen::Vector3d d = p[static_cast<size_t>(b.child)] - p[static_cast<size_t>(b.joint)];
    if (!(d.norm() > 1e-9)) {
      rot[i] = parent;
      continue;
    }
    if (b.left_from >= 0) {
      const Eigen::Vector3d l =
          p[static_cast<size_t>(b.left_to)] - p[static_cast<size_t>(b.left_from)];
      rot[i] = frame_rotation(b.tpose_dir, Eigen::Vector3d::UnitX(), d, l);
    } else {
      // Minimal rotation from where the parent carries the T-pose direction: no invented twist.
      const Eigen::Vector3d carried = parent * b.tpose_dir;
      rot[i] = Eigen::Quaterniond::FromTwoVectors(carried, d).toRotationMatrix() * parent;
    }
  }
}

void AvatarRetargeter::prepare(AvatarPose& out) const {
  const size_t n = bones_.size();
  const auto J = static_cast<size_t>(num_joints_);
  out.names = &names_;
  out.local_rotations.resize(n);
  out.local_positions.resize(n);
  out.world_rotations.resize(n);
  out.scratch.joint_positions.resize(J);
  out.scratch.joint_rotations.resize(J);
  out.scratch.bone_rotations.resize(n);
}

void AvatarRetargeter::finish(AvatarPose& out) const {
  const std::vector<Eigen::Vector3d>& p = out.scratch.joint_positions;
  const std::vector<Eigen::Matrix3d>& rot = out.scratch.bone_rotations;
  const size_t n = bones_.size();
  out.names = &names_;
  out.local_rotations.resize(n);
  out.local_positions.resize(n);
  out.world_rotations.resize(n);
  out.hips_position = to_unity(p[static_cast<size_t>(bones_[0].joint)]);
  for (size_t i = 0; i < n; ++i) {
    const Bound& b = bones_[i];
    const Eigen::Matrix3d parent =
        b.parent < 0 ? Eigen::Matrix3d::Identity() : rot[static_cast<size_t>(b.parent)];
    const Eigen::Quaterniond local(Eigen::Matrix3d(parent.transpose() * rot[i]));
    out.local_rotations[i] = to_unity(local.normalized());
    out.world_rotations[i] = to_unity(Eigen::Quaterniond(rot[i]).normalized());
    const Eigen::Vector3d v =
        b.parent < 0 ? p[static_cast<size_t>(b.joint)]
                     : Eigen::Vector3d(
                           parent.transpose() *
                           (p[static_cast<size_t>(b.joint)] -
                            p[static_cast<size_t>(bones_[static_cast<size_t>(b.parent)].joint)]));
    out.local_positions[i] = to_unity(v);
  }
}

Status AvatarRetargeter::from_positions(const float* joints, AvatarPose& out) const {
  std::vector<Eigen::Vector3d>& p = out.scratch.joint_positions;
  p.resize(static_cast<size_t>(num_joints_));
  for (int j = 0; j < num_joints_; ++j) {
    p[static_cast<size_t>(j)] =
        Eigen::Vector3d(joints[3 * j], joints[3 * j + 1], joints[3 * j + 2]);
    if (!p[static_cast<size_t>(j)].allFinite())
      return error(Errc::kInvalidArgument, "avatar: non-finite position of joint '" +
                                               skel_.names[static_cast<size_t>(j)] + "'");
  }
  world_from_positions(p, out.scratch.bone_rotations);
  finish(out);
  return Status::ok();
}

Status AvatarRetargeter::from_rotations(const Eigen::Quaterniond* local_rotations,
                                        const Eigen::Vector3d* local_translations,
                                        AvatarPose& out) const {
  std::vector<Eigen::Vector3d>& p = out.scratch.joint_positions;
  std::vector<Eigen::Quaterniond>& w = out.scratch.joint_rotations;
  p.resize(static_cast<size_t>(num_joints_));
  w.resize(static_cast<size_t>(num_joints_));
  skeleton::forward_kinematics_frame(skel_, local_rotations, local_translations, p.data(),
                                     w.data());
  for (int j = 0; j < num_joints_; ++j)
    if (!p[static_cast<size_t>(j)].allFinite() || !w[static_cast<size_t>(j)].coeffs().allFinite())
      return error(Errc::kInvalidArgument, "avatar: non-finite rotation/translation of joint '" +
                                               skel_.names[static_cast<size_t>(j)] + "'");
  std::vector<Eigen::Matrix3d>& rot = out.scratch.bone_rotations;
  rot.resize(bones_.size());
  for (size_t i = 0; i < bones_.size(); ++i)
    rot[i] = w[static_cast<size_t>(bones_[i].joint)].normalized().toRotationMatrix() *
             rest_correction_[i];
  finish(out);
  return Status::ok();
}

}  // namespace anim::avatar
