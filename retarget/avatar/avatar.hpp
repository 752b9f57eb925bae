#pragma once
// Human skeleton -> VRM / Unity humanoid bones (HumanBodyBones names), as local rotations relative
// to a T-pose plus the hips position - what VMC receivers (VSeeFace, Warudo, VNyan, EVMC4U, ...)
// apply to a normalised humanoid avatar.
//
// Convention of a bone rotation: every avatar bone has a T-pose frame aligned with the world
// (VRM "normalised" bones); world_rotation(bone) turns the T-pose bone into the current pose, and
// local(bone) = world_rotation(parent)^-1 * world_rotation(bone). Identity everywhere = T-pose,
// avatar facing +z, arms along x.
//
// Handedness (docs/retarget.md, "Avatar coordinates"): rotations are computed in our motion frame
// (right-handed, y up, character forward +z, so its left is +x) and converted to Unity
// (left-handed, y up, forward +z, left is -x) by mirroring x:
//   p_unity = (-x, y, z),   q_unity (x, y, z, w) = (qx, -qy, -qz, qw).
// A character walking toward +z in our data walks toward +z (Unity forward) on the avatar.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::avatar {

// Right-handed (ours) <-> Unity left-handed, by mirroring x. Self-inverse.
Eigen::Vector3d to_unity(const Eigen::Vector3d& p);
Eigen::Quaterniond to_unity(const Eigen::Quaterniond& q);

// One avatar bone: which source joint it sits on and how its direction is measured.
struct BoneSpec {
  std::string name;           // HumanBodyBones name, e.g. "LeftUpperArm"
  std::string joint;          // source skeleton joint at the bone's origin
  std::string child;          // joint the bone points to ("" = no direction: inherits parent)
  std::string parent;         // parent avatar bone ("" for Hips)
  Eigen::Vector3d tpose_dir;  // bone direction in the T-pose, our frame (left = +x, up = +y)
  // Optional twist reference (Hips, Spine, Chest): the vector left_from -> left_to is the bone's
  // T-pose +x ("left" in our frame).
  std::string left_from, left_to;
};

// Built-in mapping for our 21-joint Bandai-style skeleton (Hips, Spine, Chest, Neck, Head,
// Shoulder_L, UpperArm_L, LowerArm_L, Hand_L, ..., UpperLeg_L, LowerLeg_L, Foot_L, Toes_L, ...)
// to 21 HumanBodyBones (Hips ... RightToes; Shoulder_* -> *Shoulder).
std::vector<BoneSpec> bandai_bone_map();

// Output of AvatarRetargeter. Reuse one pose per stream: its vectors (and the scratch) keep their
// size, so after the first frame - or from the start, after AvatarRetargeter::prepare() - a call
// does not allocate (the daemon runs it on its real-time publisher thread).
struct AvatarPose {
  std::vector<std::string> const* names = nullptr;          // bone names (owned by the retargeter)
  Eigen::Vector3d hips_position = Eigen::Vector3d::Zero();  // Unity frame, metres
  std::vector<Eigen::Quaterniond> local_rotations;          // Unity frame, per bone
  std::vector<Eigen::Vector3d> local_positions;             // Unity frame, offset from parent
  std::vector<Eigen::Quaterniond> world_rotations;          // Unity frame, per bone

  // Working memory of the retargeter, not results. It lives here rather than in the retargeter
  // so that its methods stay const and safe to call from several threads, one pose each.
  struct Scratch {
    std::vector<Eigen::Vector3d> joint_positions;     // per source joint, our frame
    std::vector<Eigen::Quaterniond> joint_rotations;  // per source joint, our frame
    std::vector<Eigen::Matrix3d> bone_rotations;      // per bone, world, our frame
  } scratch;
};

class AvatarRetargeter {
 public:
  // Binds the bone map to a skeleton's joint names (the order of every input frame). Errors name
  // the bone and the missing joint.
  static Result<AvatarRetargeter> create(const skeleton::Skeleton& skel,
                                         std::vector<BoneSpec> bones = bandai_bone_map());

  const std::vector<std::string>& bone_names() const { return names_; }
  int num_bones() const { return static_cast<int>(names_.size()); }
  int num_joints() const { return num_joints_; }

  // Sizes every vector of `out` for this retargeter (allocates; call it outside the real-time
  // loop), so that even the first from_positions()/from_rotations() into it does not allocate.
  void prepare(AvatarPose& out) const;

  // From world joint positions (J*3 values, metres, our frame, y up). Twist about a limb's own
  // axis is not observable from positions; limbs take the minimal rotation from their parent.
  Status from_positions(const float* joints, AvatarPose& out) const;
  // From local joint rotations of the source skeleton (size J, relative to its rest pose, as in
  // BvhMotion) and the root translation: the rest pose of `skel` is mapped onto the T-pose with
  // a per-bone constant correction, so any rest pose works.
  Status from_rotations(const Eigen::Quaterniond* local_rotations,
                        const Eigen::Vector3d* local_translations, AvatarPose& out) const;

 private:
  struct Bound {
    int joint = -1, child = -1, parent = -1, left_from = -1, left_to = -1;
    Eigen::Vector3d tpose_dir;
  };
  void finish(AvatarPose& out) const;
  void world_from_positions(const std::vector<Eigen::Vector3d>& p,
                            std::vector<Eigen::Matrix3d>& rot) const;

  skeleton::Skeleton skel_;
  int num_joints_ = 0;
  std::vector<std::string> names_;
  std::vector<Bound> bones_;
  std::vector<Eigen::Matrix3d> rest_correction_;  // per bone: T-pose frame -> rest frame
};

}  // namespace anim::avatar
