#pragma once
// Per-joint limits, named like ros2_control's joint_limits (joint_limits/joint_limits.hpp):
// a has_* flag says whether the matching value is enforced. Units: rad (or m for prismatic
// joints), per second, per second^2, per second^3.
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace urdf {
class ModelInterface;
}

namespace anim::safety {

struct JointLimits {
  std::string name;
  bool has_position_limits = false;
  double min_position = 0.0;
  double max_position = 0.0;
  bool has_velocity_limits = false;
  double max_velocity = 0.0;
  bool has_acceleration_limits = false;
  double max_acceleration = 0.0;
  bool has_jerk_limits = false;
  double max_jerk = 0.0;
  bool has_effort_limits =
      false;  // carried for transports (torque clamps); not used by the limiter
  double max_effort = 0.0;
};

// Plain-array constructor so callers that already parsed a URDF (retarget/robot) need not hand
// us a urdf::ModelInterface. Any span may be empty (= no such limit); non-empty spans must have
// names.size() entries. A NaN entry means "no limit" for that joint; lower > upper is an error.
Result<std::vector<JointLimits>> limits_from_arrays(std::span<const std::string> names,
                                                    std::span<const double> lower,
                                                    std::span<const double> upper,
                                                    std::span<const double> velocity,
                                                    std::span<const double> effort = {});

// Limits of the named joints as the URDF states them (<limit lower upper velocity effort>).
// Revolute/prismatic joints get position limits; continuous joints get none; velocity = 0 in
// the URDF means "not given". Unknown joint names are an error naming the joint.
// If `joint_names` is empty, all movable non-mimic joints are returned in urdfdom's name-sorted
// order (the model does not keep file order; limits_from_urdf_file does).
Result<std::vector<JointLimits>> limits_from_urdf(const urdf::ModelInterface& model,
                                                  std::span<const std::string> joint_names = {});

// Loads a URDF file with urdfdom and calls limits_from_urdf. With no names given, the movable
// (non-mimic) joints come in the order they appear in the file -- the order robot drivers and
// retarget/robot use -- not urdfdom's name-sorted order.
Result<std::vector<JointLimits>> limits_from_urdf_file(
    const std::string& path, std::span<const std::string> joint_names = {});

// Checks what the online limiter needs: finite position limits (when present) with min < max,
// and finite, strictly positive velocity, acceleration and jerk limits on every joint.
// The message names the joint and the missing/invalid key.
Status validate_for_limiter(std::span<const JointLimits> joints);

}  // namespace anim::safety
