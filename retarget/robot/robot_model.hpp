#pragma once
// A robot loaded from URDF (via urdfdom) as a flat kinematic tree with Eigen transforms.
//
// Why our own tree instead of KDL chains at run time: whole-body IK needs the pose and Jacobian of
// ~12 links per iteration; one parents-first pass over all links is several times cheaper than
// one KDL chain solver per task. KDL stays the reference: kdl_tree.hpp builds a KDL::Tree from
// the same model and the tests check both agree.
//
// Conventions: URDF frames (right-handed, z up, x forward for Unitree robots), metres, radians.
// The floating base is the root link (the child of a `floating` joint to "world" if the URDF has
// one, else the URDF root link); its pose is part of RobotState, not of q.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::retarget {

enum class JointType { kRevolute, kContinuous, kPrismatic };

// One actuated degree of freedom (URDF revolute / continuous / prismatic joint).
struct RobotJoint {
  std::string name;
  JointType type = JointType::kRevolute;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // in the joint frame (unit)
  // Limits from <limit>; continuous joints get -inf/+inf positions. velocity/effort are 0 when
  // the URDF gives none (urdfdom's default).
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  double max_velocity = 0.0;
  double max_effort = 0.0;
  int child_link = -1;  // index into RobotModel::links()
};

struct RobotLink {
  std::string name;
  int parent = -1;  // parent link index, -1 for the base; parents come before children
  int joint = -1;   // index of the actuated joint between parent and this link, -1 if fixed
  // Transform parent link frame -> joint frame (URDF <origin>), for fixed joints the whole
  // parent -> child transform.
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
};

class RobotModel {
 public:
  // Parses a URDF file / string. Errors name the file; links not connected to the base, joint
  // types we cannot drive (planar, floating below the base) and zero axes are rejected.
  static Result<RobotModel> load_urdf_file(const std::string& path);
  static Result<RobotModel> load_urdf_string(const std::string& xml,
                                             const std::string& name_for_errors);

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  const std::string& urdf_xml() const { return xml_; }
  const std::vector<RobotLink>& links() const { return links_; }
  // Actuated joints in URDF file order (the order of every q / qd vector).
  const std::vector<RobotJoint>& joints() const { return joints_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  int link_index(std::string_view name) const;   // -1 if absent
  int joint_index(std::string_view name) const;  // -1 if absent
  std::vector<std::string> joint_names() const;
  std::vector<std::string> link_names() const;

  // World poses of every link for a base pose and joint positions q (size dof()).
  // `out` is resized to links().size(); parents-first single pass, no other allocation.
  void forward_kinematics(const Eigen::Isometry3d& base, const Eigen::VectorXd& q,
                          std::vector<Eigen::Isometry3d>& out) const;

  // Clamps q into [lower, upper] per joint.
  void clamp_to_limits(Eigen::VectorXd& q) const;

 private:
  std::string name_;
  std::string source_;
  std::string xml_;
  std::vector<RobotLink> links_;
  std::vector<RobotJoint> joints_;
};

}  // namespace anim::retarget
