#pragma once
// Forward kinematics: local rotations + translations -> world joint positions.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::skeleton {

// World positions of every joint, float32 [frames, J, 3] row-major, metres, y up.
std::vector<float> world_positions(const BvhMotion& motion);

// Same, in double, plus world rotations [frames * J] if `world_rotations` is non-null.
void forward_kinematics(const BvhMotion& motion, std::vector<Eigen::Vector3d>* world_positions,
                        std::vector<Eigen::Quaterniond>* world_rotations);

// One frame: local rotations/translations per joint (size J) -> world positions (size J).
void forward_kinematics_frame(const Skeleton& skeleton, const Eigen::Quaterniond* local_rotations,
                              const Eigen::Vector3d* local_translations,
                              Eigen::Vector3d* world_positions,
                              Eigen::Quaterniond* world_rotations /* may be null */);

}  // namespace anim::skeleton
