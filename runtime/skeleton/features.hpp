#pragma once
// The HumanML3D-style redundant motion representation, generalised to any skeleton with J joints
// (joint 0 = root) and C foot-contact joints. Per feature frame k (velocities from k to k+1, so T
// position frames give T-1 feature frames), in this order:
//
//   part          offset            size      meaning
//   root_ang_vel  0                 1         half the yaw change of the facing frame k -> k+1
//   (rad) root_lin_vel  1                 2         root xz displacement k -> k+1 in the facing
//   frame of k+1 root_height   3                 1         root y (metres) ric           4 3(J-1)
//   joints 1..J-1 minus root (x,z), rotated to face +z rot6d         4+3(J-1)          6(J-1) local
//   rotations of joints 1..J-1 relative to the
//                                             parent, first two columns of the matrix (c0, c1)
//   local_vel     4+9(J-1)          3J        world displacement k -> k+1 rotated into facing frame
//   k contacts      4+9(J-1)+3J       C         1 if |displacement|^2 of the foot joint < threshold
//
// HumanML3D (J=22, C=4: joints 7,10 left, 8,11 right) -> 4+63+126+66+4 = 263.
// Bandai (files have 22 joints; joint_Root, a constant zero joint, is dropped, leaving J=21
// with Hips as root; C=4: Foot_L, Toes_L, Foot_R, Toes_R) -> 4+60+120+63+4 = 251. See docs/data.md.
//
// Facing frame: across = (hip_r - hip_l) + (shoulder_r - shoulder_l), forward = up x across
// projected on xz; the facing rotation maps forward onto +z (a rotation about y).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::skeleton {

struct FeaturePart {
  int offset = 0;
  int size = 0;
};

struct FeatureLayout {
  std::string name;    // "humanml3d", "bandai", ...
  Skeleton skeleton;   // the J joints the features describe (joint 0 = root)
  int num_joints = 0;  // J
  FeaturePart root_ang_vel, root_lin_vel, root_height, ric, rot6d, local_vel, contacts;
  int dim = 0;  // total feature size F
  // Joints that define the facing direction.
  int hip_left = -1, hip_right = -1, shoulder_left = -1, shoulder_right = -1;
  std::vector<int> contact_joints;  // C joints, in feature order
  double contact_threshold =
      0.002;  // squared displacement per frame (m^2), HumanML3D value at 20 fps
  int fps = 20;

  // Index of joint j's first ric value (j in 1..J-1), etc.
  int ric_index(int joint) const { return ric.offset + 3 * (joint - 1); }
  int rot6d_index(int joint) const { return rot6d.offset + 6 * (joint - 1); }
  int local_vel_index(int joint) const { return local_vel.offset + 3 * joint; }
};

// Computes all offsets from the skeleton and joint choices.
Result<FeatureLayout> make_layout(std::string name, const Skeleton& skeleton, int hip_left,
                                  int hip_right, int shoulder_left, int shoulder_right,
                                  std::vector<int> contact_joints, double contact_threshold,
                                  int fps);
// HumanML3D 22-joint, 263-D, 20 fps.
const FeatureLayout& humanml3d_layout();
// Layout of our Bandai dataset: 21 joints (Hips root), 251-D, 30 fps. The skeleton's offsets are
// the rest offsets of the Bandai files (metres), usable for BVH export.
const FeatureLayout& bandai_layout();
// By name ("humanml3d" or "bandai").
Result<FeatureLayout> layout_by_name(const std::string& name);

// Input of the encoder: T frames of world positions [T, J, 3] (metres, y up) and optionally the
// local rotations [T, J] (quaternions, relative to the parent). Without rotations the rot6d part
// is filled by rotations computed from positions (rest pose of the layout skeleton aligned to
// the observed bones).
struct EncodeInput {
  const float* positions = nullptr;                     // [T, J, 3]
  const Eigen::Quaterniond* local_rotations = nullptr;  // [T, J] or null
  int64_t frames = 0;                                   // T >= 2
};

// Features [T-1, F] row-major.
Result<std::vector<float>> encode(const FeatureLayout& layout, const EncodeInput& input);

enum class NonFinitePolicy {
  kError,     // any NaN/Inf in the input -> kInvalidArgument Status naming frame and column
  kSanitize,  // NaN/Inf -> 0 and values clamped to +-1e4 before decoding; output always finite
};

// "recover_from_ric": features [T, F] -> world positions [T, J, 3] (float, metres). Matches the
// HumanML3D pipeline for the 263-D layout. Never crashes: wrong sizes or non-finite values give a
// Status (kError) or are sanitised (kSanitize).
Result<std::vector<float>> recover_positions(const FeatureLayout& layout, const float* features,
                                             int64_t frames,
                                             NonFinitePolicy policy = NonFinitePolicy::kError);

// Decodes the rot6d part of one frame into local rotations (J entries; the root's entry is the
// facing rotation of that frame, recovered from the integrated root angular velocity).
// `frame` indexes the same T frames; returns [T, J] quaternions.
Result<std::vector<Eigen::Quaterniond>> recover_local_rotations(const FeatureLayout& layout,
                                                                const float* features,
                                                                int64_t frames);

// 6D <-> rotation (first two columns of the matrix; Gram-Schmidt on decode).
void rotation_to_6d(const Eigen::Matrix3d& r, double out[6]);
Eigen::Matrix3d rotation_from_6d(const double in[6]);

// Normalisation helpers: (x - mean) / std and the inverse, in place on [frames, F].
void normalize(std::vector<float>& features, const std::vector<float>& mean,
               const std::vector<float>& std);
void denormalize(std::vector<float>& features, const std::vector<float>& mean,
                 const std::vector<float>& std);

}  // namespace anim::skeleton
